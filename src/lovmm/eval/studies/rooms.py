"""The map's own rooms against each household scene's floor plan, as JSON.

For every household scene (``lovmm.registry.SCENES``) the map is built the way the agent builds it
(``lovmm.demos.household.scene_map``: the agent's default embedder, ``lseg-tiny``, unless
``--embedder`` says otherwise), its rooms are found from the map alone (``lovmm.mapping.rooms``:
free space cut at doorways and narrow passages, each room named by the furniture its cells score
as) and scored against the scene's floor plan, which the map never sees::

    python -m lovmm.eval.studies.rooms [--embedder lseg-tiny] [--scenes bedroom-a ...] \\
        [--out benchmarks/results/rooms_lseg_tiny.json]

Per floor-plan room: the found room with the largest IoU with it and that IoU (cells of the map's
enclosed area, ``binary_fill_holes(floor | obstacle)``, whose centre lies in the room's extent,
against the found room's cells), whether that room's type is the floor-plan room's type
(``rooms.room_type`` of its name: "guest room" is a bedroom, "office room" an office), and per
scene the number of rooms found. The room vocabulary's indicator weights were set while looking
at these scenes' lseg-tiny maps (the evidence each room's furniture gave), so the naming rate is
not a held-out number.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from lovmm.eval.studies import command
from lovmm.models.precision import cpu_label


def floor_plan(scene: str) -> list[tuple[str, np.ndarray]]:
    """The scene's floor plan: (room name, extent [[x0, x1], [y0, y1]])."""
    import pybullet as p

    from lovmm.registry import SCENES

    client = p.connect(p.DIRECT)
    try:
        layout = SCENES.build(scene).load(client)
        return [(r.name, np.asarray(r.extent, dtype=np.float64)) for r in layout.rooms]
    finally:
        p.disconnect(client)


def score_scene(grid: Any, plan: list[tuple[str, np.ndarray]]) -> dict[str, Any]:
    """Found rooms against the floor plan (see the module docstring)."""
    from scipy import ndimage

    from lovmm.mapping.rooms import room_type, rooms_of_map

    found = rooms_of_map(grid)
    house = ndimage.binary_fill_holes(grid.floor | grid.obstacle)
    xs = grid.origin[0] + (np.arange(grid.shape[0]) + 0.5) * grid.cell_size
    ys = grid.origin[1] + (np.arange(grid.shape[1]) + 0.5) * grid.cell_size
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    rows = []
    for name, e in plan:
        truth = house & (X >= e[0, 0]) & (X < e[0, 1]) & (Y >= e[1, 0]) & (Y < e[1, 1])
        ious = [float((truth & f.mask).sum() / max(1, (truth | f.mask).sum())) for f in found]
        best = int(np.argmax(ious)) if ious else -1
        want = room_type(name)
        got = found[best] if best >= 0 else None
        rows.append({"room": name, "type": want, "found": got.name if got else None,
                     "found_type": got.type if got else None, "iou": round(ious[best], 4) if got else 0.0,
                     "name_ok": bool(got is not None and got.type == want),
                     "found_scores": {k: round(v, 3) for k, v in sorted(got.scores.items(), key=lambda kv: -kv[1])
                                      if v > 0} if got else {},
                     "found_evidence_m2": got.evidence if got else {}})
    return {"rooms_source": grid.meta.get("rooms_source"), "n_floor_plan": len(plan), "n_found": len(found),
            "found": [{"name": f.name, "type": f.type, "extent": np.round(f.extent, 3).tolist(),
                       "area_m2": round(float(f.mask.sum()) * grid.cell_size**2, 2)} for f in found],
            "rooms": rows}


def main(argv: list[str] | None = None) -> int:
    """Build every scene's map, find its rooms, score them, write the JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--embedder", default=None, help="map embedder (default: the agent's, lseg-tiny)")
    ap.add_argument("--scenes", nargs="*", default=None, help="scene names (default: every registered scene)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default=None, help="JSON file (default: stdout)")
    args = ap.parse_args(argv)

    import torch

    torch.set_num_threads(args.threads)
    from lovmm.core.atomic import atomic_write_json
    from lovmm.demos.household import default_embedder, embedder_label, scene_map
    from lovmm.registry import SCENES

    embedder = args.embedder or default_embedder()
    scenes = args.scenes or SCENES.names()
    t0 = time.perf_counter()
    per_scene = {}
    for scene in scenes:
        grid = scene_map(scene, embedder=embedder)
        if grid.meta.get("rooms_source") != "map":
            raise SystemExit(f"{scene}: the map holds rooms from {grid.meta.get('rooms_source')!r}, not its own "
                             "(unset LOVMM_MAP_ROOMS)")
        per_scene[scene] = score_scene(grid, floor_plan(scene))
        r = per_scene[scene]
        print(f"  {scene}: {r['n_found']} found / {r['n_floor_plan']} in the plan; " + ", ".join(
            f"{x['room']} -> {x['found']} iou {x['iou']:.3f} {'ok' if x['name_ok'] else 'WRONG NAME'}"
            for x in r["rooms"]), file=sys.stderr)
    rooms = [x for r in per_scene.values() for x in r["rooms"]]
    summary = {
        "floor_plan_rooms": len(rooms),
        "mean_iou": round(float(np.mean([x["iou"] for x in rooms])), 4) if rooms else None,
        "min_iou": round(float(np.min([x["iou"] for x in rooms])), 4) if rooms else None,
        "rooms_iou_at_least_0.8": sum(x["iou"] >= 0.8 for x in rooms),
        "names_right": sum(x["name_ok"] for x in rooms),
        "scenes_with_the_plan's_room_count": sum(r["n_found"] == r["n_floor_plan"] for r in per_scene.values()),
        "scenes": len(per_scene),
        "wrong_names": [f"{s}: {x['room']} ({x['type']}) named {x['found_type']}" for s, r in per_scene.items()
                        for x in r["rooms"] if not x["name_ok"]],
    }
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).parent, check=False).stdout.strip()
    except OSError:
        commit = ""
    result = {
        "meta": {"command": command("rooms", argv if argv is not None else sys.argv[1:]),
                 "embedder": embedder_label(embedder), "commit": commit, "threads": args.threads,
                 "cpu": cpu_label(), "seconds": round(time.perf_counter() - t0, 1),
                 "about": "rooms found by the map (lovmm.mapping.rooms) against the scene floor plan; the room "
                          "vocabulary's weights were set while looking at these maps, so naming is not held out"},
        "summary": summary,
        "scenes": per_scene,
    }
    if args.out:
        atomic_write_json(args.out, result)
    else:
        json.dump(result, sys.stdout, indent=1)
    print(json.dumps(summary, indent=1), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
