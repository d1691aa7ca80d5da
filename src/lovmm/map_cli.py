"""``lovmm map build|show|export-embedder``: build a scene's map, draw one (with a query), or export
a trained pixel embedder's checkpoint as the safetensors file ``--embedder lseg-tiny:FILE`` reads.

A CLI verb at the top of the layers (beside ``lovmm.cli``): it uses both the map (``lovmm.mapping``)
and the perception package above it (``export-embedder``)."""

from __future__ import annotations

import argparse
import json
import sys
import time

from lovmm.mapping.embedders import DEFAULT_EMBEDDER
from lovmm.registry import RegistryError

USAGE_ERRORS: tuple[type[BaseException], ...] = (ValueError, RegistryError, FileNotFoundError, RuntimeError)


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="lovmm map", description="Build or show a vision-language grid map.",
                                 epilog="examples:\n  lovmm map build --scene guest-room --out guest.npz\n"
                                 "  lovmm map build --scene guest-room --embedder semantic --out oracle.npz   "
                                 "# ground-truth segmentation\n"
                                 "  lovmm map show guest.npz --query \"the table in the guest room\" --out guest.png\n"
                                 "  lovmm map export-embedder runs/lseg_tiny/version_0/checkpoints/last.ckpt --out mine.safetensors",
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="action", required=True)
    b = sub.add_parser("build", help="move a camera through a scene and write its map (.npz)")
    b.add_argument("--scene", required=True, help="a SCENES plugin name (`lovmm plugins`) or 'test-room'")
    b.add_argument("--out", required=True, help="output map file (.npz)")
    b.add_argument("--cell", type=float, default=0.05, help="cell size in metres (default 0.05)")
    b.add_argument("--embedder", default=DEFAULT_EMBEDDER,
                   help=f"a MAP_EMBEDDERS plugin, or NAME:WEIGHTS (default {DEFAULT_EMBEDDER}, the learned embedder with "
                   "its shipped weights; lseg-tiny:FILE reads a .safetensors or a `lovmm fit` .ckpt; semantic = the "
                   "ground-truth oracle)")
    b.add_argument("--embedder-args", default="{}", help='JSON keyword arguments of the embedder, e.g. \'{"pretrained": null}\'')
    b.add_argument("--seed", type=int, default=0, help="scene seed (varies only the look of textured scenes)")
    b.add_argument("--spacing", type=float, default=1.0, help="metres between camera stops of the coverage pattern")
    s = sub.add_parser("show", help="draw a map, and a query's region and standing pose, as a PNG")
    s.add_argument("file", help="map file written by `lovmm map build`")
    s.add_argument("--query", default=None, help="a workspace phrase to localise, e.g. 'bedroom sofa'")
    s.add_argument("--out", required=True, help="output PNG")
    s.add_argument("--labels", action="store_true",
                   help="draw every cell's argmax over the vocabulary (what the map thinks is where) instead of colours")
    e = sub.add_parser("export-embedder", help="write a pixel-embedder checkpoint (`lovmm fit`) as a .safetensors file")
    e.add_argument("checkpoint", help="a .ckpt `lovmm fit --config configs/perception/lseg_tiny.yaml` wrote")
    e.add_argument("--out", required=True, help="output file (.safetensors)")
    e.add_argument("--command", default=None, help="the command that trained it, recorded in the file")
    return ap


def _build(args: argparse.Namespace) -> int:
    import pybullet as p

    from lovmm.mapping.builder import build_map
    from lovmm.mapping.scene import open_scene

    if not args.out.endswith(".npz"):
        raise ValueError(f"--out must end in .npz, got '{args.out}'")
    try:
        kwargs = json.loads(args.embedder_args)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--embedder-args is not JSON ({exc.msg}); give e.g. '{{\"pretrained\": null}}'") from None
    if not isinstance(kwargs, dict):
        raise ValueError(f"--embedder-args must be a JSON object like '{{\"pretrained\": null}}', got {args.embedder_args!r}")
    from lovmm.mapping.embedders import embedder_spec
    from lovmm.registry import MAP_EMBEDDERS

    spec = embedder_spec(args.embedder)
    spec = {**({"name": spec} if isinstance(spec, str) else spec), **kwargs}
    embedder = MAP_EMBEDDERS.build(spec)  # a bad name or weights file fails before the scene loads
    scene = open_scene(args.scene, seed=args.seed)
    try:
        t0 = time.perf_counter()
        grid = build_map(scene, cell_size=args.cell, embedder=embedder,
                         spacing=args.spacing, scene_name=args.scene, progress=True)
        dt = time.perf_counter() - t0
    finally:
        p.disconnect(scene.client)
    path = grid.save(args.out)
    size = path.stat().st_size
    print(json.dumps({
        "map": str(path), "scene": args.scene, "frames": grid.meta["n_frames"], "seconds": round(dt, 2),
        "shape": list(grid.shape), "cell": grid.cell_size, "observed_cells": len(grid.observed),
        "dim": grid.dim, "mb": round(size / 1e6, 4), "dense_float32_mb": round(grid.dense_float32_bytes() / 1e6, 3),
        "embedder": grid.meta["embedder"], "oracle": bool(grid.meta["embedder_info"].get("oracle")),
    }))
    return 0


def _export(args: argparse.Namespace) -> int:
    from lovmm.perception.weights import file_digest, load_weights, save_weights

    if not args.out.endswith(".safetensors"):
        raise ValueError(f"--out must end in .safetensors, got '{args.out}'")
    if not args.checkpoint.endswith(".ckpt"):
        raise ValueError(f"give a .ckpt `lovmm fit` wrote, got '{args.checkpoint}'")
    net, info = load_weights(args.checkpoint)
    info = {k: v for k, v in info.items() if k not in ("format", "dim", "widths", "text_dim", "path", "source")}
    info["command"] = args.command or "lovmm fit --config configs/perception/lseg_tiny.yaml"
    path = save_weights(net, args.out, info)
    print(json.dumps({"weights": str(path), "sha256": file_digest(path), "bytes": path.stat().st_size,
                      "steps": info.get("steps"), "trained_on": info.get("trained_on")}))
    return 0


def _show(args: argparse.Namespace) -> int:
    from lovmm.core.grid import GridMap
    from lovmm.mapping.query import localize
    from lovmm.mapping.render import save_labels_png, save_map_png

    if not args.out.lower().endswith(".png"):
        raise ValueError(f"--out must end in .png, got '{args.out}'")
    grid = GridMap.load(args.file)
    if args.labels:
        if args.query is not None:
            raise ValueError("--labels draws the whole vocabulary; leave out --query")
        print(json.dumps({"png": str(save_labels_png(grid, args.out))}))
        return 0
    result = localize(grid, args.query) if args.query is not None else None
    out = save_map_png(grid, args.out, result)
    info = {"png": str(out)}
    if result is not None:
        info.update({
            "query": result.phrase, "referent": result.referent, "score": round(result.score, 4),
            "cells": result.n_cells, "center": [round(float(v), 3) for v in result.center],
            "standing_pose": [round(float(v), 3) for v in result.standing_xy_yaw], "aimed": result.aimed,
        })
    print(json.dumps(info))
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm map``; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line error / help
        return int(exc.code or 0)
    from lovmm.errors import exit_on_user_error

    try:
        # bad input (a LovmmError, or one of USAGE_ERRORS the map code raises): one line, exit 2
        return exit_on_user_error({"build": _build, "show": _show, "export-embedder": _export}[args.action], args,
                                  "lovmm map", also=USAGE_ERRORS)
    except KeyboardInterrupt:
        print("lovmm map: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
