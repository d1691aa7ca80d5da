"""Do the simulator's 6-DoF tasks need 6-DoF? The oracle against the best 3-DoF (yaw-only) policy, as JSON.

``oracle`` is the simulator's expert (ground-truth object and receptacle poses, full SE(3)
place). ``oracle-3dof`` is that expert squeezed into what a 3-DoF method such as CLIPort or
LOVMM without its SE(3) heads can output: a place position, a yaw, roll = pitch = 0, and the
height read off the place heightmap the way ``LOVMMModule.act`` does without SE(3) heads
(z = observed height at the place pixel + observed height at the pick pixel, i.e. the carried
object keeps its pick height above its base). It keeps the expert's pick, its yaw, and puts the
tool where the object's centre lands over the expert's target centre, so it is an upper bound
of what a 3-DoF model can do: a task on which it scores like the oracle does not tell 6-DoF
methods from 3-DoF ones. Episodes are the test split's seeds (``lovmm.eval.runner.eval_seeds``);
a seed whose layout cannot be built is counted, not scored::

    python -m lovmm.eval.studies.oracle_3dof --seeds 50 --out benchmarks/results/oracle_3dof_50seeds.json
    python -m lovmm.eval.studies.oracle_3dof --seeds 20 --tilt-errors 0,3,6,10,15 --out benchmarks/results/oracle_tilt_tolerance.json
    python -m lovmm.eval.studies.oracle_3dof --seeds 20 --bins 8 --out benchmarks/results/oracle_binned_8.json

``--tilt-errors`` instead runs the full oracle with its place orientation off by each angle (about
a random horizontal axis): the roll/pitch precision a learned SE(3) head needs. ``--bins K`` runs it
with its place orientation as a model with K yaw bins outputs it (the bin's yaw, roll and pitch of
the SE(3) heads' targets, against the exact Euler ones): what the targets allow at perfect regression.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from lovmm.eval.studies import command

DEFAULT_TASKS = (
    "carpet-bed-put-block-in-bowl-6dof,carpet-bed-pack-shapes-6dof,"
    "ground-drawer-sort-toys-6dof,basket-table-put-towels-6dof"
)


def yaw_only(quat_xyzw: np.ndarray) -> np.ndarray:
    """The quaternion (x, y, z, w) with its roll and pitch removed: a pure rotation about z by its yaw."""
    x, y, z, w = (float(v) for v in quat_xyzw)
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


def three_dof_place(
    place_pose: np.ndarray, obj_in_tool: np.ndarray, pick_obs: Any, place_obs: Any, pick_xyz: np.ndarray
) -> np.ndarray:
    """The yaw-only place pose (place-workspace frame) closest to the expert's ``place_pose``.

    Roll and pitch are zeroed; x, y are chosen so the carried object's centre (``obj_in_tool``:
    its pose in the tool frame) lands over where the expert puts it; z is the place heightmap at
    that pixel plus the pick heightmap at ``pick_xyz``, clipped to the workspace's height range,
    as in ``LOVMMModule.act``'s SE(2) branch.
    """
    from lovmm import geometry
    from lovmm.sim import poses

    place_pose = np.asarray(place_pose, dtype=np.float64)
    q = yaw_only(place_pose[3:])
    offset = np.asarray(obj_in_tool[:3], dtype=np.float64)
    xy = place_pose[:2] + poses.rotate(place_pose[3:], offset)[:2] - poses.rotate(q, offset)[:2]
    b = place_obs.bounds
    h, w = place_obs.height.shape
    row, col = geometry.xyz_to_pixel(np.array([xy[0], xy[1], 0.0]), b)
    row, col = min(max(row, 0), h - 1), min(max(col, 0), w - 1)
    prow, pcol = geometry.xyz_to_pixel(pick_xyz, pick_obs.bounds)
    prow, pcol = (
        min(max(prow, 0), pick_obs.height.shape[0] - 1),
        min(max(pcol, 0), pick_obs.height.shape[1] - 1),
    )
    z = float(place_obs.height[row, col]) + float(pick_obs.height[prow, pcol])
    z = float(np.clip(z, 0.0, float(b[2, 1] - b[2, 0])))
    return np.concatenate([[xy[0], xy[1], b[2, 0] + z], q])


def make_policies() -> tuple[Any, Any]:
    """(the oracle, the yaw-only 3-DoF oracle) as ``lovmm.eval`` policies of the tabletop env."""
    from lovmm.eval.episodes import OraclePolicy
    from lovmm.sim import poses

    class YawOnlyOracle(OraclePolicy):
        """The expert's move as a 3-DoF policy outputs it (see the module docstring)."""

        name = "oracle-3dof"

        def act(self, env, pick_obs, place_obs, lang):
            out = super().act(env, pick_obs, place_obs, lang)
            body = env.task.plan()[0]
            pick_world = env.pick_ws.to_world(out["pick_pose"])
            obj_in_tool = poses.multiply(poses.invert(pick_world), env.world.pose(body))
            out["place_pose"] = three_dof_place(
                out["place_pose"],
                obj_in_tool,
                pick_obs,
                pick_obs if place_obs is None else place_obs,
                out["pick_pose"][:3],
            )
            return out

    return OraclePolicy(), YawOnlyOracle()


def tilted_by(quat_xyzw: np.ndarray, error_deg: float, rng: np.random.Generator) -> np.ndarray:
    """The orientation turned by ``error_deg`` about a random horizontal axis (world frame): a roll and
    pitch error of that size in a random direction, the yaw about the same."""
    from lovmm import geometry

    phi = rng.uniform(0.0, 2.0 * np.pi)
    half = np.radians(error_deg) / 2.0
    dq = np.array([np.cos(phi) * np.sin(half), np.sin(phi) * np.sin(half), 0.0, np.cos(half)])
    return geometry.quat_multiply(dq, np.asarray(quat_xyzw, dtype=np.float64))


def turned_oracle(name: str, turn: Any) -> Any:
    """The expert (``OraclePolicy``) with every place orientation (quaternion x, y, z, w) replaced by
    ``turn(quat)``; its position and the pick stay the expert's."""
    from lovmm.eval.episodes import OraclePolicy

    class TurnedOracle(OraclePolicy):
        def act(self, env, pick_obs, place_obs, lang):
            out = super().act(env, pick_obs, place_obs, lang)
            place = np.asarray(out["place_pose"], dtype=np.float64).copy()
            place[3:] = turn(place[3:])
            return {**out, "place_pose": place}

    policy = TurnedOracle()
    policy.name = name
    return policy


def tilt_tolerance(tasks: list[str], n_seeds: int, errors_deg: list[float], log: Any = None) -> dict[str, Any]:
    """TSR (%) of the full oracle whose every place orientation is off by each of ``errors_deg``
    (``tilted_by``, a fixed generator per task and error): how precise an SE(3) head must be."""

    def tilted_oracle(error_deg: float, seed: int) -> Any:
        rng = np.random.default_rng(seed)
        return turned_oracle(f"oracle-tilt-{error_deg:g}deg", lambda q: tilted_by(q, error_deg, rng))

    results: dict[str, Any] = {}
    for task in tasks:
        row = {f"{err:g}": score(task, n_seeds, tilted_oracle(err, k)) for k, err in enumerate(errors_deg)}
        results[task] = row
        if log is not None:
            print(f"{task}: " + ", ".join(f"{e} deg {v['tsr_percent']} %" for e, v in row.items()), file=log, flush=True)
    return results


def binned_place(quat_xyzw: np.ndarray, n_rotations: int, tilt: str) -> np.ndarray:
    """The place orientation as an SE(3) model with ``n_rotations`` yaw bins outputs it (``LOVMMModule.act``:
    ``quat_from_euler(roll, pitch, bin yaw)``) when its heads predicted their training targets exactly.

    ``tilt="axis"``: roll and pitch that point the tool axis where the expert's does at the bin's yaw
    (``geometry.tilt_at_yaw``, the targets the SE(3) heads train on); ``tilt="euler"``: the expert's
    own Euler roll and pitch (the targets before, which turn the tilt with the bin's yaw error).
    """
    from lovmm import geometry

    roll, pitch, yaw = geometry.euler_from_quat(np.asarray(quat_xyzw, dtype=np.float64))
    at = geometry.bin_to_yaw(geometry.yaw_to_bin(yaw, n_rotations), n_rotations)
    if tilt == "axis":
        roll, pitch = geometry.tilt_at_yaw(roll, pitch, yaw, at)
    elif tilt != "euler":
        raise ValueError(f"tilt must be 'axis' or 'euler', not {tilt!r}")
    return geometry.quat_from_euler(float(roll), float(pitch), at)


def binned_policies(n_rotations: int) -> list[Any]:
    """The expert with its place orientation through ``binned_place`` (both tilt conventions)."""
    return [turned_oracle(f"oracle-{n_rotations}-bins-{tilt}", lambda q, tilt=tilt: binned_place(q, n_rotations, tilt))
            for tilt in ("axis", "euler")]


def score(task: str, n_seeds: int, policy: Any) -> dict[str, Any]:
    """TSR (%), solved and scored episodes of ``policy`` on the first ``n_seeds`` test seeds of ``task``
    (seeds whose layout cannot be built are listed, not scored)."""
    from lovmm.eval.episodes import is_unbuildable
    from lovmm.eval.runner import eval_seeds, run_episode

    records = [run_episode(task, "test", seed, policy, nav="map")[0] for seed in eval_seeds("test", n_seeds)]
    done = [r for r in records if not is_unbuildable(r)]
    return {
        "tsr_percent": round(100 * float(np.mean([r["tsr"] for r in done])), 1) if done else None,
        "solved": sum(bool(r["solved"]) for r in done),
        "episodes": len(done),
        "unbuildable_seeds": [int(r["seed"]) for r in records if is_unbuildable(r)],
    }


def evaluate(tasks: list[str], n_seeds: int, log: Any = None, bins: int | None = None) -> dict[str, Any]:
    """TSR (%) and solved episodes of both policies on the first ``n_seeds`` test seeds of each task
    (with ``bins``: of the two ``binned_policies`` instead)."""
    results: dict[str, Any] = {}
    for task in tasks:
        policies = make_policies() if bins is None else binned_policies(bins)
        row = {policy.name: score(task, n_seeds, policy) for policy in policies}
        results[task] = row
        if log is not None and bins is not None:
            print(f"{task}: " + ", ".join(f"{k} {v['tsr_percent']} %" for k, v in row.items()), file=log, flush=True)
        elif log is not None:
            o, y = row["oracle"], row["oracle-3dof"]
            print(
                f"{task}: oracle {o['tsr_percent']} % ({o['solved']}/{o['episodes']} solved), "
                f"yaw-only oracle {y['tsr_percent']} % ({y['solved']}/{y['episodes']} solved)",
                file=log,
                flush=True,
            )
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", default=DEFAULT_TASKS, help="comma-separated tabletop task names")
    ap.add_argument("--seeds", type=int, default=20, help="test seeds per task")
    ap.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    ap.add_argument("--tilt-errors", default=None, metavar="DEG,DEG,...",
                    help="instead: the full oracle with its place roll/pitch off by each of these degrees "
                         "(how precise an SE(3) head must be), e.g. 0,3,6,10,15")
    ap.add_argument("--bins", type=int, default=None, metavar="K",
                    help="instead: the expert with its place orientation as a model with K yaw bins outputs it, "
                         "roll and pitch at the bin's yaw (the SE(3) heads' targets) against the exact Euler ones")
    args = ap.parse_args(argv)
    if args.bins is not None and args.bins < 1:
        print(f"oracle_3dof: error: --bins must be >= 1 yaw bins, not {args.bins}", file=sys.stderr)
        return 2
    errors = None
    if args.tilt_errors is not None:
        try:
            errors = [float(x) for x in args.tilt_errors.split(",") if x.strip()]
        except ValueError:
            errors = []
        if not errors or any(e < 0 or e > 90 for e in errors):
            print(f"oracle_3dof: error: --tilt-errors takes degrees in [0, 90] separated by commas, got "
                  f"{args.tilt_errors!r}", file=sys.stderr)
            return 2
    tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    from lovmm.sim.env import tabletop_task_names

    unknown = [t for t in tasks if t not in tabletop_task_names()]
    if unknown or args.seeds < 1:
        what = (
            f"unknown task(s) {', '.join(unknown)}" if unknown else f"--seeds must be >= 1, not {args.seeds}"
        )
        print(
            f"oracle_3dof: error: {what}; tasks are tabletop task names such as {DEFAULT_TASKS.split(',')[0]}",
            file=sys.stderr,
        )
        return 2
    if errors is not None:
        report = {
            "what": "TSR of the simulator's expert whose every place orientation is turned by the given angle "
                    "about a random horizontal axis (a roll/pitch error of that size): how precise the SE(3) "
                    "heads must be; test-split seeds",
            "command": command("oracle_3dof", sys.argv[1:] if argv is None else argv),
            "seeds": args.seeds, "tilt_errors_deg": errors,
            "results": tilt_tolerance(tasks, args.seeds, errors, log=sys.stderr),
        }
        return _emit(report, args.out)
    if args.bins is not None:
        report = {
            "what": f"TSR of the simulator's expert whose place orientation is what an SE(3) model with {args.bins} "
                    "yaw bins outputs when its heads hit their targets exactly (LOVMMModule.act: "
                    "quat_from_euler(roll, pitch, bin yaw)): 'axis' = roll and pitch that point the tool axis "
                    "where the expert's does at the bin's yaw (geometry.tilt_at_yaw, the SE(3) heads' training "
                    "targets), 'euler' = the expert's exact Euler roll and pitch (the targets before); test-split seeds",
            "command": command("oracle_3dof", sys.argv[1:] if argv is None else argv),
            "seeds": args.seeds, "bins": args.bins,
            "results": evaluate(tasks, args.seeds, log=sys.stderr, bins=args.bins),
        }
        return _emit(report, args.out)
    report = {
        "what": "TSR of the simulator's expert ('oracle': ground-truth poses, full SE(3) place) and of the same "
        "expert restricted to 3-DoF ('oracle-3dof': roll = pitch = 0, z from the heightmaps as "
        "LOVMMModule.act without SE(3) heads); test-split seeds. TSR as the tasks define it: in the "
        "6-DoF tasks a target counts only when seated in its tilted receptacle (Task.seated: flush on "
        "its floor, aligned with it within a few degrees)",
        "command": command("oracle_3dof", sys.argv[1:] if argv is None else argv),
        "seeds": args.seeds,
        "results": evaluate(tasks, args.seeds, log=sys.stderr),
    }
    return _emit(report, args.out)


def _emit(report: dict[str, Any], out: str | None) -> int:
    """Write the report to ``out`` (atomically) when given, print it; exit status 0."""
    if out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(Path(out), report)
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
