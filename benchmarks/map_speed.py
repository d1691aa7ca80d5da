"""Map-building speed, query latency and map size per scene, as JSON.

    python benchmarks/map_speed.py [--scenes bedroom-a office-room ...] [--threads 2] [--cell 0.05]

For each scene: frames per second of ``build_map`` with the ``semantic`` embedder (rendering,
back-projection, embedding and accumulation; the text encoder is loaded before timing), the
milliseconds per ``localize`` query (its workspace phrases, text encoding included), the map
file size in MB and that of a dense float32 grid of the same area and embedding dimension.
Goals (issue 4): >= 30 frames/s; map >= 10x smaller than the dense float32 grid.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def bench_scene(name: str, cell: float, repeats: int) -> dict:
    """Build, save and query one scene's map; returns its numbers."""
    import pybullet as p

    from lovmm.mapping import build_map, localize, open_scene

    scene = open_scene(name)
    try:
        t0 = time.perf_counter()
        grid = build_map(scene, cell_size=cell, embedder="semantic", scene_name=name)
        build_s = time.perf_counter() - t0
        phrases = list(scene.workspace_names) or sorted(set(scene.categories.values()) - {"floor", "wall"})[:2]
    finally:
        p.disconnect(scene.client)
    with tempfile.TemporaryDirectory() as tmp:
        size = grid.save(Path(tmp) / "map.npz").stat().st_size
    found = {}
    t0 = time.perf_counter()
    for _ in range(repeats):
        for phrase in phrases:
            try:
                q = localize(grid, phrase)
                found[phrase] = [round(float(v), 3) for v in q.standing_xy_yaw]
            except ValueError as exc:
                found[phrase] = f"error: {exc}"
    query_ms = (time.perf_counter() - t0) * 1000 / max(1, repeats * len(phrases))
    dense = grid.dense_float32_bytes()
    return {
        "scene": name,
        "frames": grid.meta["n_frames"],
        "build_s": round(build_s, 3),
        "frames_per_s": round(grid.meta["n_frames"] / build_s, 1),
        "query_ms": round(query_ms, 2),
        "grid": list(grid.shape),
        "observed_cells": len(grid.observed),
        "dim": grid.dim,
        "map_mb": round(size / 1e6, 4),
        "dense_float32_mb": round(dense / 1e6, 3),
        "size_ratio": round(dense / size, 1),
        "standing_poses": found,
    }


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print one JSON document."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", nargs="*", default=None, help="scene names (default: every SCENES plugin, else test-room)")
    ap.add_argument("--threads", type=int, default=2, help="torch threads (default 2)")
    ap.add_argument("--cell", type=float, default=0.05)
    ap.add_argument("--repeats", type=int, default=3, help="times each query is repeated")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from lovmm.mapping.text import encode_texts
    from lovmm.registry import SCENES

    scenes = args.scenes
    if not scenes:
        try:
            scenes = SCENES.names() or ["test-room"]
        except ImportError:
            scenes = ["test-room"]
    encode_texts(["warm up"])  # load the text encoder outside the timings
    rows = [bench_scene(s, args.cell, args.repeats) for s in scenes]
    total_frames = sum(r["frames"] for r in rows)
    total_s = sum(r["build_s"] for r in rows)
    summary = {
        "threads": args.threads,
        "cell": args.cell,
        "embedder": "semantic",
        "frames_per_s": round(total_frames / total_s, 1),
        "query_ms_mean": round(sum(r["query_ms"] for r in rows) / len(rows), 2),
        "min_size_ratio": min(r["size_ratio"] for r in rows),
        "goals": {"frames_per_s>=30": total_frames / total_s >= 30,
                  "map>=10x_smaller": min(r["size_ratio"] for r in rows) >= 10},
        "scenes": rows,
    }
    json.dump(summary, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
