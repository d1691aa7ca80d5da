"""How well do trained SE(3) heads read the tilt? Tilt and z error of checkpoints on held-out 6-DoF demos, as JSON.

Each checkpoint's SE(3) head is run at the demonstration's own place pixel and yaw bin (so the
transport's mistakes are left out: this is the head's error alone), and its tool axis, composed
with the bin's yaw as ``act()`` does, is compared with the demonstration's. The oracle needs the
tool within about 3 degrees to seat a block in the deep tilted bowls
(``benchmarks/results/oracle_tilt_tolerance.json``). Demos are household demos (``lovmm demos``)
of the 6-DoF seen tasks, of a split the checkpoints were not trained on::

    lovmm demos --task G --split test --n 30 --out runs/se3_tilt/demos
    lovmm demos --task H --split test --n 30 --out runs/se3_tilt/demos
    python -m lovmm.eval.studies.se3_tilt --demos runs/se3_tilt/demos --split test \\
        --checkpoint se3local-seed0=runs/table1_v2/select/lovmm-se3local/seed-0/best.ckpt ... \\
        --out benchmarks/results/se3_tilt.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

import numpy as np

from lovmm.eval.studies import command

TASKS = ("livingroom-carpet-bed-pack-shapes-6dof", "livingroom-carpet-bed-put-block-in-bowl-6dof")


def tilt_errors(ckpt: str, demos: str, split: str, tasks: tuple[str, ...], at: str = "demo") -> dict[str, Any]:
    """Per task: tilt error (degrees) and |z error| (cm) of the checkpoint's head on every demo step.

    ``at="demo"``: the head reads the window at the demo's place pixel and yaw bin. ``at="transport"``:
    at the place pixel and bin the model itself chose (its own pick, then its transport, as at test),
    scored only on the steps where that pixel is within one model pixel of the demo's (so it is on the
    same receptacle and the demo's tilt is the right answer); ``near_demo`` is the share of such steps.
    """
    if at not in ("demo", "transport"):
        raise SystemExit(f"se3_tilt: --at is 'demo' or 'transport', got {at!r}")
    import torch

    from lovmm import geometry
    from lovmm.data.datasets import DemoDataset
    from lovmm.models.loading import load_agent
    from lovmm.models.modules import yaw_to_bin

    model = load_agent(ckpt)
    if model.place.se3 is None:
        raise SystemExit(f"se3_tilt: {ckpt} has no SE(3) heads (a 3-DoF model); give a checkpoint with model.se3 set")
    ds = DemoDataset(demos, list(tasks), split=split, image_shape=model.image_shape,
                     place_fine_shape=model.place_fine_shape)
    k = model.place.n_rotations
    tilt: dict[str, list[float]] = {t: [] for t in tasks}
    zerr: dict[str, list[float]] = {t: [] for t in tasks}
    steps: dict[str, int] = {t: 0 for t in tasks}
    model.eval()
    with torch.no_grad():
        for i in range(len(ds)):
            s = ds[i]
            steps[s["task"]] += 1
            batch = {key: torch.as_tensor(np.asarray(v))[None] for key, v in s.items() if key not in ("lang", "task")}
            fine = batch["place_fine"].float() if "place_fine" in batch else None
            if at == "demo":
                place_bin = yaw_to_bin(batch["place_yaw"], k)
                out = model.place(batch["pick_img"].float(), batch["place_img"].float(), model.text([s["lang"]]),
                                  batch["pick_px"], batch["place_px"], place_bin, {}, place_fine=fine)
            else:
                out = model.predict_batch(batch["pick_img"].float(), batch["place_img"].float(), [s["lang"]],
                                          place_fine=fine)
                place_bin = out["place_rot"]
                if float((out["place_px"][0] - batch["place_px"][0]).abs().max()) > 1:
                    continue
            roll, pitch, z = (float(v) for v in out["se3"][0])
            bin_yaw = float(place_bin[0]) * 2 * math.pi / k
            pred = geometry.quat_to_matrix(geometry.quat_from_euler(roll, pitch, bin_yaw))[:, 2]
            true = geometry.quat_to_matrix(geometry.quat_from_euler(
                float(s["place_roll"]), float(s["place_pitch"]), float(s["place_yaw"])))[:, 2]
            tilt[s["task"]].append(math.degrees(math.acos(max(-1.0, min(1.0, float(pred @ true))))))
            zerr[s["task"]].append(100 * abs(z - float(s["place_z"])))
    out: dict[str, Any] = {}
    for t in tasks:
        e = np.asarray(tilt[t])
        if not e.size:
            out[t] = {"steps": 0}
            continue
        out[t] = {"steps": int(e.size), "tilt_deg_median": round(float(np.median(e)), 2),
                  "tilt_deg_mean": round(float(e.mean()), 2),
                  "within_3deg": round(float((e <= 3).mean()), 3), "within_6deg": round(float((e <= 6).mean()), 3),
                  "z_cm_median": round(float(np.median(zerr[t])), 2)}
        if at == "transport":
            out[t]["near_demo"] = round(e.size / max(steps[t], 1), 3)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--demos", required=True, help="demo folder with the 6-DoF tasks' held-out split")
    ap.add_argument("--split", default="test")
    ap.add_argument("--checkpoint", action="append", required=True, help="NAME=PATH, one per checkpoint")
    ap.add_argument("--tasks", default=",".join(TASKS))
    ap.add_argument("--at", default="demo", choices=("demo", "transport"),
                    help="read the head at the demo's place pixel and bin (default) or at the model's own choice")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", help="write the JSON here (else stdout)")
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(args.threads)
    tasks = tuple(t for t in args.tasks.split(",") if t)
    results: dict[str, Any] = {}
    for spec in args.checkpoint:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            raise SystemExit(f"se3_tilt: --checkpoint takes NAME=PATH, got {spec!r}")
        results[name] = {"checkpoint": path, **tilt_errors(path, args.demos, args.split, tasks, args.at)}
        print(name, json.dumps({t.split("-", 2)[2]: results[name][t] for t in tasks}), file=sys.stderr)
    report = {"command": command("se3_tilt", argv if argv is not None else sys.argv[1:]),
              "demos": args.demos, "split": args.split, "at": args.at,
              "what": ("tilt error of the SE(3) head at the demo's place pixel and yaw bin (the head alone; the "
                       "transport's errors left out)" if args.at == "demo" else
                       "tilt error of the SE(3) head at the model's own place pixel and bin, on the steps where that "
                       "pixel is within one model pixel of the demo's (near_demo: their share)"),
              "results": results}
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, report)
    else:
        print(json.dumps(report, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
