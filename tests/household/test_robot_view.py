"""The robot's own view (camera-to-robot calibration) and navigation with the base controller.

The observation is the calibrated area in front of wherever the robot stands, and the poses
chosen on it go to the world through the robot's pose; ``view="workspace-gt"`` is the
ground-truth-frame oracle. Navigation is checked against the simulator's bodies at every step,
and the occupancy grid follows the objects the robot moves.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lovmm import geometry
from lovmm.nav import plan_and_drive
from lovmm.sim import objects, poses
from lovmm.sim.household_env import OvmmEnv

TASK = "bedroom-sofa-pack-boxes"  # blocks on the sofa seat, 0.42 m above the floor


def _at(pose: np.ndarray, view: str = "robot", seed: int = 0) -> OvmmEnv:
    """The episode of ``seed`` with the robot placed at ``pose`` (x, y, yaw): same scene, same objects."""
    env = OvmmEnv(TASK, "test", seed, view=view)
    env.reset(start_pose=pose)
    return env


def _centroid(env: OvmmEnv, body: int) -> np.ndarray:
    rr, cc = np.nonzero(env.segmentation() == body)
    return np.array([rr.mean(), cc.mean()])


def _expected_pixel(env: OvmmEnv, body: int) -> np.ndarray:
    """Where the calibration says the body's centre shows: world -> view frame (via the base pose) -> pixel."""
    vx, vy, vyaw = geometry.view_frame(env.base)
    rel = env.world.pose(body)[:2] - (vx, vy)
    local = np.array([rel @ (math.cos(vyaw), math.sin(vyaw)), rel @ (-math.sin(vyaw), math.cos(vyaw)), 0.0])
    return np.array(geometry.xyz_to_pixel(local, geometry.default_bounds((0.0, 0.0))), dtype=float) + 0.5


def _visible_block(env: OvmmEnv) -> int:
    seg = env.segmentation()
    counts = {b: int((seg == b).sum()) for b in env.world.objects if env.world.objects[b].kind == "block"}
    return max(counts, key=counts.get)


def test_a_robot_off_its_mark_sees_a_shifted_rotated_cut_off_workspace() -> None:
    with OvmmEnv(TASK, "test", 0) as probe:
        probe.reset()
        stand = probe.standing_pose("bedroom sofa")
    heading = np.array([math.cos(stand[2]), math.sin(stand[2]), 0.0])
    with _at(stand) as env:
        assert env.view == "robot" and env.observed_workspace().name == "bedroom sofa"
        block = _visible_block(env)
        canonical = _centroid(env, block)
        assert np.allclose(canonical, _expected_pixel(env, block), atol=1.5)
        sofa = {b for b, c in env.layout.categories.items() if c == "bedroom sofa"}
        assert np.isin(env.segmentation(), list(sofa | set(env.world.objects))).all()  # all sofa seat and objects
    with _at(stand - 0.2 * heading) as env:  # stopped 20 cm short
        shifted = _centroid(env, block)
        assert shifted[0] == pytest.approx(canonical[0], abs=1.0)
        assert shifted[1] - canonical[1] == pytest.approx(0.2 / geometry.PIXEL_SIZE, abs=1.5)  # 64 columns further
        near = env.segmentation()[:, :50]  # the near 16 cm of the view: the floor in front of the sofa
        floors = {b for b, c in env.layout.categories.items() if c == "floor"}
        assert np.isin(near, list(floors)).mean() > 0.95
        assert env.layout.workspace("bedroom sofa").view_coverage(env.base) == pytest.approx(0.6, abs=0.03)
    with _at(stand + np.array([0.0, 0.0, math.radians(15)])) as env:  # turned 15 degrees
        turned = _centroid(env, block)
        assert np.allclose(turned, _expected_pixel(env, block), atol=1.5)
        assert np.linalg.norm(turned - canonical) > 5
        assert env.layout.workspace("bedroom sofa").view_coverage(env.base) < 0.95  # part of the seat is cut off
        # a pick chosen on this image lands on the block: the pose goes to the world through the robot's pose
        rr, cc = np.nonzero(env.segmentation() == block)
        px = (int(np.median(rr)), int(np.median(cc)))
        pick = poses.make_pose(geometry.pixel_to_xyz(px, env.observe().height, env.observe().bounds))
        res = env.pick(pick)
        assert res.ok and env.held == block


def test_the_ground_truth_view_is_a_named_oracle_that_ignores_where_the_robot_stopped() -> None:
    with OvmmEnv(TASK, "test", 0) as probe:
        probe.reset()
        stand = probe.standing_pose("bedroom sofa")
    with _at(stand, view="workspace-gt") as a, _at(stand + np.array([0.05, 0.1, math.radians(10)]), "workspace-gt") as b:
        assert a.view == b.view == "workspace-gt"
        assert (a.observe().color == b.observe().color).all()  # the workspace's frame, wherever the robot is
        pick, place = b.oracle_act()
        assert b.step(pick, place).ok
    with _at(stand) as robot, _at(stand, view="workspace-gt") as gt:  # on the mark both views agree
        assert (robot.observe().color == gt.observe().color).all()


def test_the_oracle_works_from_a_pose_the_map_might_give() -> None:
    """Standing a few centimetres and degrees off, the oracle picks what the robot sees and places right."""
    with OvmmEnv("bedroom-sofa-chair-pack-google-seq", "test", 1) as env:
        env.reset()
        off = np.array([0.03, -0.04, math.radians(3)])
        assert plan_and_drive(env, env.standing_pose("bedroom sofa") + off).ok
        pick, _ = env.oracle_act()
        assert env.view_frame.contains_xy(pick[:3])
        assert env.pick(pick).ok
        assert plan_and_drive(env, env.standing_pose("bedroom chair") - off).ok
        place = env.oracle_place()  # in the frame of the view the robot has now
        res = env.place(place)
        assert res.ok and res.tsr > 0


def test_navigation_checks_every_step_against_the_bodies_and_stops_before_one() -> None:
    with OvmmEnv(TASK, "test", 2) as env:
        env.reset()
        stale = env.grid  # planned on before the crate below existed
        goal = env.standing_pose("bedroom sofa")
        path = plan_and_drive(env, goal, grid=stale)  # drive there once to learn the route ...
        assert path.ok and np.allclose(env.base, goal)
        mid = path.path[len(path.path) // 2]
        env.reset()
        crate = objects.make_box_body(env.world, poses.make_pose([mid[0], mid[1], 0.2]), np.array([0.3, 0.3, 0.4]),
                                      "gray", mass=0.0)
        nav = plan_and_drive(env, goal, grid=stale)  # ... then it is blocked by a crate the map does not show
        assert not nav.ok and f"body {crate}" in nav.reason and nav.collided_with
        assert np.hypot(*(env.base[:2] - mid)) > 0.3  # stopped short of it
        assert np.hypot(*(env.base[:2] - mid)) < 0.3 + 0.4  # and just short: it drove until the next step would touch
    with OvmmEnv(TASK, "test", 2) as env:
        env.reset()
        x, y, _ = env.start
        objects.make_box_body(env.world, poses.make_pose([x + 0.2, y, 0.2]), np.array([0.1, 0.1, 0.4]), "gray", mass=0.0)
        nav = plan_and_drive(env, env.standing_pose("bedroom sofa"))
        assert not nav.ok and "at the start" in nav.reason and np.allclose(env.base, env.start)  # the first step too


def test_the_occupancy_follows_the_objects_the_robot_moves() -> None:
    task = "laundry-bathroom-basket-pack-shoes"  # shoes on the laundry floor go into the basket in the bathroom
    with OvmmEnv(task, "test", 0) as env:
        env.reset()
        plan_and_drive(env, env.standing_pose("laundry room floor"))
        pick, _ = env.oracle_act()
        here = env.grid.world_to_cell(env.view_frame.point_to_world(pick[:3])[:2])
        assert env.grid.obstacle[here]  # the shoe about to be picked
        assert env.pick(pick).ok
        body = env.held
        assert not env.grid.obstacle[here]  # carried: no longer where it was
        assert plan_and_drive(env, env.standing_pose("bathroom sink")).ok
        assert env.place(env.oracle_place()).ok
        there = env.grid.world_to_cell(env.world.pose(body)[:2])
        assert env.grid.obstacle[there] and not env.grid.obstacle[here]
