"""The 6-DoF tasks need 6-DoF: a target counts only when it is seated in its tilted receptacle, which
the oracle's SE(3) place does and a 3-DoF place (roll = pitch = 0, height from the heightmap) does not.

``lovmm.eval.studies.oracle_3dof --seeds 50`` measures the rates; this runs a handful of seeds of each
task, and moves objects by hand to check what the success test counts.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lovmm.eval.episodes import is_unbuildable
from lovmm.eval.runner import eval_seeds, run_episode
from lovmm.eval.studies import oracle_3dof
from lovmm.sim import objects, poses
from lovmm.sim.demos import split_seed
from lovmm.sim.env import TabletopEnv
from lovmm.task_table import TASK_TABLE

SIX_DOF = sorted({t.tabletop for t in TASK_TABLE if t.six_dof})
N_SEEDS = 5


def test_the_four_tabletop_6dof_tasks():
    assert SIX_DOF == sorted(
        [
            "carpet-bed-pack-shapes-6dof",
            "carpet-bed-put-block-in-bowl-6dof",
            "ground-drawer-sort-toys-6dof",
            "basket-table-put-towels-6dof",
        ]
    )


@pytest.mark.parametrize("task", SIX_DOF)
def test_the_oracle_solves_what_a_yaw_only_oracle_cannot(task):
    oracle, yaw_only = oracle_3dof.make_policies()
    seeds = eval_seeds("test", N_SEEDS)
    full = [run_episode(task, "test", s, oracle)[0] for s in seeds]
    three = [run_episode(task, "test", s, yaw_only)[0] for s in seeds]
    assert not any(is_unbuildable(r) for r in full + three)
    assert all(r["solved"] for r in full), [(r["seed"], r["tsr"]) for r in full]
    solved = sum(r["solved"] for r in three)
    assert solved < len(seeds) / 3, f"{task}: the yaw-only oracle solved {solved} of {len(seeds)} episodes"
    assert np.mean([r["tsr"] for r in three]) < 0.5
    # the yaw-only oracle really placed without roll and pitch
    for r in three:
        for step in r["steps"]:
            qx, qy = step["place_pose"][3:5]
            assert abs(qx) < 1e-9 and abs(qy) < 1e-9


def _tilted_env(task: str) -> tuple[TabletopEnv, int, np.ndarray]:
    """A train episode whose first target's receptacle is tilted by more than 10 degrees, with the
    oracle's target pose of that object (seated, a few mm above the floor)."""
    for i in range(12):
        env = TabletopEnv(task, "train", split_seed("train", i))
        env.reset()
        body, target = env.task.plan()
        up = poses.rotate(target[3:], np.array([0.0, 0.0, 1.0]))
        if up[2] < math.cos(math.radians(10)):
            return env, body, target
        env.close()
    raise AssertionError(f"{task}: no tilted receptacle in 12 train episodes")


def _about_x(pose: np.ndarray, degrees: float) -> np.ndarray:
    half = math.radians(degrees) / 2
    return poses.multiply(pose, poses.make_pose([0.0, 0.0, 0.0], [math.sin(half), 0.0, 0.0, math.cos(half)]))


@pytest.mark.parametrize("task", SIX_DOF)
def test_only_a_target_seated_in_its_tilted_receptacle_counts(task):
    env, body, target = _tilted_env(task)
    with env:
        world = env.world
        world.set_pose(body, target)
        assert env.tsr > 0, "seated at the oracle's target: counts"
        # Same place, upright as a 3-DoF place leaves it: its centre is inside, it does not count.
        heading = poses.rotate(target[3:], np.array([1.0, 0.0, 0.0]))
        world.set_pose(body, poses.make_pose(target[:3], poses.yaw_quat(math.atan2(heading[1], heading[0]))))
        assert env.tsr == 0.0
        # Aligned but held 2 cm above the floor (jammed on the walls or the rim): does not count.
        world.set_pose(body, poses.multiply(target, poses.make_pose([0.0, 0.0, 0.02])))
        assert env.tsr == 0.0
        # Leaning 15 degrees off the floor: does not count; 5 degrees only for the toys (they lean
        # on their compartment's walls on a steep floor).
        world.set_pose(body, _about_x(target, 15.0))
        assert env.tsr == 0.0
        world.set_pose(body, _about_x(target, 5.0))
        assert (env.tsr > 0) == task.startswith("ground-drawer")


@pytest.mark.parametrize("task", SIX_DOF)
def test_the_planar_check_counts_what_lies_over_its_receptacle_however_it_sits(task):
    """tsr_planar (CLIPort's kind of check) counts the upright, the raised and the leaning target
    that the seated check refuses, and agrees with it when the target is seated."""
    env, body, target = _tilted_env(task)
    with env:
        world = env.world
        world.set_pose(body, target)
        assert env.tsr_planar == env.tsr > 0
        heading = poses.rotate(target[3:], np.array([1.0, 0.0, 0.0]))
        for pose in (poses.make_pose(target[:3], poses.yaw_quat(math.atan2(heading[1], heading[0]))),
                     poses.multiply(target, poses.make_pose([0.0, 0.0, 0.02])), _about_x(target, 15.0)):
            world.set_pose(body, pose)
            assert env.tsr == 0.0 and env.tsr_planar > 0
        assert env.tsr == 0.0  # the planar check left the headline check as it was
        world.set_pose(body, poses.multiply(target, poses.make_pose([0.3, 0.3, 0.0])))  # beside it: neither
        assert env.tsr_planar == 0.0


def test_made_to_measure_receptacles_fit_their_targets():
    with TabletopEnv("carpet-bed-pack-shapes-6dof", "train", split_seed("train", 0)) as env:
        env.reset()
        t = env.task
        verts = np.concatenate(objects.polygon(t.targets[0].shape, float(t.targets[0].size[0])))
        assert 2 * t.box.inner[:2] == pytest.approx(verts.max(axis=0) - verts.min(axis=0) + 0.004)
    with TabletopEnv("ground-drawer-sort-toys-6dof", "train", split_seed("train", 1)) as env:
        env.reset()
        t = env.task
        for toy, comp in zip(t.targets, t.target_container):
            assert comp is t.compartment[toy.body] and comp.name == t.target.name
            assert abs(math.remainder(t._heading(toy), math.pi / 2)) <= math.radians(2) + 1e-3
            fits = (
                sorted(2 * comp.inner[:2] - toy.size[:2])
                if abs(math.remainder(t._heading(toy), math.pi)) < 0.1
                else sorted(2 * comp.inner[:2] - toy.size[1::-1])
            )
            assert 0.0045 < fits[0] and fits[1] < 0.01
    with TabletopEnv("basket-table-put-towels-6dof", "train", split_seed("train", 0)) as env:
        env.reset()
        for towel, plate in env.task.pairs:
            assert plate.inner[0] - math.hypot(*towel.size[:2] / 2) == pytest.approx(0.004, abs=1e-6)
