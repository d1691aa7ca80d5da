"""Heightmap rendering, the pick and place primitives and their failures, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lovmm import geometry
from lovmm.data.episode import save_episode
from lovmm.nav import plan_and_drive
from lovmm.sim import objects, poses
from lovmm.sim.demos import DemoError, generate_episode, split_seed
from lovmm.sim.env import TabletopEnv, tabletop_task_names
from lovmm.sim.workspace import Workspace
from lovmm.sim.world import SimError, World


@pytest.mark.parametrize("renderer", ["tiny", "egl"])
def test_heightmap_puts_a_block_where_it_is(renderer):
    # Real runs import the plugins (torch) before any world exists; importing torch *after* an EGL
    # context was made crashes inside Mesa, so keep that order here too.
    tabletop_task_names()
    try:
        world = World(renderer)
    except SimError as exc:
        pytest.skip(str(exc))
    with world:
        ws = Workspace("test", poses.make_pose([0.3, -0.2, 0.4], poses.yaw_quat(0.5)))
        objects.make_box_body(world, ws.to_world(poses.make_pose([0, 0, -0.05])), np.array([1.2, 0.7, 0.1]), "gray", mass=0)
        blk = objects.block(world, ws.to_world(poses.make_pose([0.2, 0.1, 0.03])), np.array([0.04, 0.04, 0.06]), "red")
        obs, seg = world.render_workspace(ws)
        rows, cols = np.nonzero(seg == blk.body)
        centre = (rows.mean(), cols.mean())
        expect = geometry.xyz_to_pixel(np.array([0.2, 0.1, 0]), ws.bounds)
        assert abs(centre[0] - expect[0]) <= 1.0 and abs(centre[1] - expect[1]) <= 1.0
        assert 100 <= len(rows) <= 200  # 4 cm x 4 cm at 3.125 mm: ~164 pixels
        assert np.median(obs.height[seg == blk.body]) == pytest.approx(0.06, abs=1e-3)
        assert np.median(obs.height[seg != blk.body]) == pytest.approx(0.0, abs=1e-3)
        assert obs.color[int(centre[0]), int(centre[1])][0] > 150  # red


def _env(task="carpet-bed-put-block-in-bowl", seed=0):
    env = TabletopEnv(task, "train", seed)
    env.reset()
    return env


def test_primitive_failures_are_reported():
    with _env() as env:
        seg = env.segmentation("pick")
        empty = None
        for r in range(5, 315, 10):  # a background pixel far from every object
            for c in range(5, 155, 10):
                if (seg[max(r - 8, 0): r + 8, max(c - 8, 0): c + 8] == seg[r, c]).all() and env.world.objects.get(int(seg[r, c])) is None:
                    empty = (r, c)
                    break
            if empty:
                break
        pick = poses.make_pose(geometry.pixel_to_xyz(empty, env.observe("pick").height, env.pick_ws.bounds))
        place = poses.make_pose([0.0, 0.0, 0.05])
        res = env.step(pick, place)
        assert not res.ok and "nothing attached" in res.reason and env.n_steps == 1
        res = env.step(poses.make_pose([2.0, 0.0, 0.0]), place)
        assert not res.ok and "outside" in res.reason
        good_pick, good_place = env.oracle_act()
        too_tilted = poses.make_pose(good_place[:3], geometry.quat_from_euler(1.5, 0.0, 0.0))
        res = env.step(good_pick, too_tilted)
        assert not res.ok and "reach" in res.reason
        with pytest.raises(ValueError, match="7 finite numbers"):
            env.step(np.full(7, np.nan), place)


def _object_poses(env) -> dict[int, np.ndarray]:
    return {b: env.world.pose(b) for b in env.world.objects}


def test_step_is_the_robots_pick_then_place():
    with _env(seed=1) as a, _env(seed=1) as b:
        pick, place = a.oracle_act()
        res = a.step(pick, place)
        held = b.robot.pick(b.view_frame("pick"), pick, b.world.graspable_bodies())
        assert held.ok and held.reason == "holding" and b.robot.held == held.body
        b.robot.move_base(geometry.planar_pose(*b.stands["place"]))  # the tabletop robot is placed at each workspace
        placed = b.robot.place(b.view_frame("place"), place)
        assert res.ok and placed.ok and b.robot.held is None
        pa, pb = _object_poses(a), _object_poses(b)
        assert all(np.allclose(pa[k][:3], pb[k][:3], atol=1e-6) for k in pa)


def test_a_place_outside_its_workspace_moves_nothing():
    with _env(seed=2) as env:
        before = _object_poses(env)
        pick, _ = env.oracle_act()
        res = env.step(pick, poses.make_pose([3.0, 0.0, 0.05]))
        assert not res.ok and "place position" in res.reason and "outside" in res.reason and env.n_steps == 1
        after = _object_poses(env)
        assert all(np.allclose(before[k], after[k]) for k in before) and env.robot.held is None


def test_the_tabletop_version_is_the_household_workspace():
    """Same scene, same objects for the same seed, the robot at the canonical standing pose: the same images."""
    from lovmm.sim.household_env import OvmmEnv
    from lovmm.task_table import BY_TABLETOP

    task = "carpet-bed-put-block-in-bowl"
    spec = BY_TABLETOP[task]
    with _env(task, 4) as table, OvmmEnv(spec.name, "train", 4) as house:
        house.reset()
        assert house.layout.name == table.layout.name == spec.scene and table.view == house.view == "robot"
        for role, ws in (("pick", spec.pick_workspace), ("place", spec.place_workspace)):
            plan_and_drive(house, house.standing_pose(ws))
            a, b = table.observe(role), house.observe()
            assert (a.color == b.color).all() and np.allclose(a.height, b.height) and (a.bounds == b.bounds).all()
        # the tabletop oracle's poses are the household oracle's from the same standing poses
        plan_and_drive(house, house.standing_pose(spec.pick_workspace))
        (tp, tq), (hp, hq) = table.oracle_act(), house.oracle_act()
        assert np.allclose(tp, hp) and np.allclose(tq, hq, atol=1e-5)  # (the place view's surface height is measured)


def test_step_budget_ends_the_episode():
    with _env() as env:
        place = poses.make_pose([0.0, 0.0, 0.05])
        for _ in range(env.max_steps):
            env.step(poses.make_pose([5.0, 5.0, 0.0]), place)
        assert env.done and env.tsr == 0.0
        res = env.step(*[poses.make_pose([0, 0, 0])] * 2)
        assert not res.ok and res.done


def test_oracle_step_succeeds_and_tsr_rises():
    with _env("sofa-pack-boxes", 3) as env:
        before = env.tsr
        res = env.step(*env.oracle_act())
        assert res.ok and res.tsr > before


def test_same_seed_gives_identical_files(tmp_path):
    for task in ("sofa-chair-assemble-kits", "carpet-bed-put-block-in-bowl-6dof"):
        a, b = generate_episode(task, "val", split_seed("val", 1)), generate_episode(task, "val", split_seed("val", 1))
        save_episode(tmp_path / "a.npz", *a)
        save_episode(tmp_path / "b.npz", *b)
        assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    c = generate_episode("carpet-bed-put-block-in-bowl-6dof", "val", split_seed("val", 2))
    save_episode(tmp_path / "c.npz", *c)
    assert (tmp_path / "c.npz").read_bytes() != (tmp_path / "b.npz").read_bytes()


def test_failed_oracle_gives_none(monkeypatch):
    monkeypatch.setattr(TabletopEnv, "oracle_act", lambda self: (poses.make_pose([9, 9, 0]), poses.make_pose([0, 0, 0])))
    assert generate_episode("carpet-bed-pack-shapes", "train", 0) is None


def test_split_seeds_are_disjoint():
    seeds = {s: {split_seed(s, i) for i in range(300)} for s in ("train", "val", "test")}
    assert not (seeds["train"] & seeds["val"]) and not (seeds["train"] & seeds["test"]) and not (seeds["val"] & seeds["test"])
    with pytest.raises(DemoError, match="unknown split"):
        split_seed("dev", 0)


def test_bad_names_fail_with_one_line():
    with pytest.raises(Exception, match="known task"):
        TabletopEnv("no-such-task")
    with pytest.raises(ValueError, match="unknown split"):
        TabletopEnv("sofa-pack-boxes", "dev")


def test_pose_algebra_round_trips():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = poses.make_pose(rng.normal(size=3), rng.normal(size=4))
        b = poses.make_pose(rng.normal(size=3), rng.normal(size=4))
        ab = poses.multiply(a, b)
        back = poses.multiply(poses.invert(a), ab)
        assert np.allclose(back[:3], b[:3]) and np.allclose(back[3:], b[3:])
    assert poses.yaw_error(poses.yaw_quat(0.1), poses.yaw_quat(0.1 + math.pi / 2), math.pi / 2) == pytest.approx(0, abs=1e-9)


def test_a_body_that_falls_out_of_the_world_is_frozen_and_not_waited_for():
    import pybullet as p

    from lovmm.sim.world import FALLEN_Z

    with World() as world:
        objects.make_box_body(world, poses.make_pose([0, 0, -0.05]), np.array([1.0, 1.0, 0.1]), "gray", mass=0)
        resting = objects.block(world, poses.make_pose([0.0, 0.0, 0.03]), np.array([0.04, 0.04, 0.06]), "red")
        falling = objects.block(world, poses.make_pose([3.0, 0.0, 0.5]), np.array([0.04, 0.04, 0.06]), "blue")
        taken = world.settle()  # the blue block falls past FALLEN_Z (no floor under it) and is frozen there
        assert taken < 480
        assert falling.body in world.fallen and falling.body not in world.dynamic_bodies()
        assert resting.body in world.dynamic_bodies()
        z = world.pose(falling.body)[2]
        assert z < FALLEN_Z
        world.step(60)
        assert world.pose(falling.body)[2] == pytest.approx(z)  # frozen: no longer falls
        lin, _ = p.getBaseVelocity(falling.body, physicsClientId=world.cid)
        assert np.linalg.norm(lin) == 0.0


def test_a_bowl_rests_on_its_floor_disc_only():
    import pybullet as p

    with World() as world:
        floor = objects.make_box_body(world, poses.make_pose([0, 0, -0.05]), np.array([1.0, 1.0, 0.1]), "gray", mass=0)
        bwl = objects.bowl(world, poses.make_pose([0.0, 0.0, 0.007]), "red")
        world.settle()
        contacts = p.getContactPoints(bwl.body, floor, physicsClientId=world.cid)
        # the 14 wall slabs stand on the disc: a handful of points from the disc, not 4 per slab as well
        assert 1 <= len(contacts) <= 8
        assert world.pose(bwl.body)[2] == pytest.approx(0.006, abs=2e-3)  # the origin is the floor's top face
