"""Map-building speed, query latency and map size per scene, as JSON.

    python benchmarks/map_speed.py [--embedder lseg-tiny] [--scenes bedroom-a office-room ...] [--threads 2]
        [--cell 0.05] [--out benchmarks/results/map_speed_NAME.json] [--note "shared machine"]

For each scene: frames per second of ``build_map`` with the embedder (default ``lseg-tiny``, the
learned one with its shipped weights; ``semantic`` is the ground-truth oracle): rendering,
back-projection, embedding and accumulation, with the embedder and the text encoder loaded before
timing; the milliseconds per ``localize`` query (its workspace phrases, text encoding included);
the map file size in MB and that of a dense float32 grid of the same area and embedding dimension
(and of the text encoder's 384 dimensions, what a map storing full text-space features would be).
Goals (issue 11, learned embedder on 2 cores): >= 10 frames/s; (issue 4, semantic) >= 30 frames/s.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path


def bench_scene(name: str, cell: float, repeats: int, embedder) -> dict:
    """Build, save and query one scene's map; returns its numbers."""
    import pybullet as p

    from lovmm.mapping import build_map, localize, open_scene

    scene = open_scene(name)
    try:
        t0 = time.perf_counter()
        grid = build_map(scene, cell_size=cell, embedder=embedder, scene_name=name)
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
        "dense_float32_384d_mb": round(grid.shape[0] * grid.shape[1] * 384 * 4 / 1e6, 3),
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
    ap.add_argument("--embedder", default="lseg-tiny", help="a MAP_EMBEDDERS plugin or NAME:WEIGHTS (default lseg-tiny)")
    ap.add_argument("--out", default=None, help="write the JSON here (atomically) as well as to stdout")
    ap.add_argument("--note", default="", help="recorded in the JSON, e.g. 'shared machine: other jobs running'")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from lovmm.mapping.embedders import embedder_spec
    from lovmm.mapping.text import encode_texts
    from lovmm.registry import MAP_EMBEDDERS, SCENES

    embedder = MAP_EMBEDDERS.build(embedder_spec(args.embedder))  # weights loaded outside the timings

    scenes = args.scenes
    if not scenes:
        try:
            scenes = SCENES.names() or ["test-room"]
        except ImportError:
            scenes = ["test-room"]
    encode_texts(["warm up"])  # load the text encoder outside the timings
    import os

    load_start = os.getloadavg()
    rows = [bench_scene(s, args.cell, args.repeats, embedder) for s in scenes]
    total_frames = sum(r["frames"] for r in rows)
    total_s = sum(r["build_s"] for r in rows)
    import platform

    fps = total_frames / total_s
    summary = {
        "command": "python " + " ".join(["benchmarks/map_speed.py", *(argv if argv is not None else sys.argv[1:])]),
        "note": args.note,
        "cpu": platform.processor() or platform.machine(),
        "load_average": {"start": [round(v, 2) for v in load_start], "end": [round(v, 2) for v in os.getloadavg()],
                         "cores": os.cpu_count()},
        "threads": args.threads,
        "cell": args.cell,
        "embedder": embedder.spec(),
        "embedder_info": embedder.info(),
        "oracle": bool(embedder.info().get("oracle")),
        "frames_per_s": round(fps, 1),
        "query_ms_mean": round(sum(r["query_ms"] for r in rows) / len(rows), 2),
        "min_size_ratio": min(r["size_ratio"] for r in rows),
        "goals": ({"frames_per_s>=10": fps >= 10} if not embedder.info().get("oracle") else
                  {"frames_per_s>=30": fps >= 30, "map>=10x_smaller": min(r["size_ratio"] for r in rows) >= 10}),
        "scenes": rows,
    }
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, summary)
    json.dump(summary, sys.stdout, indent=1)
    print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
