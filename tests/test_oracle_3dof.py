"""lovmm.eval.studies.oracle_3dof: the yaw-only pose keeps yaw and drops roll and pitch."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lovmm.eval.studies import oracle_3dof as mod


def test_yaw_only_drops_roll_and_pitch():
    for roll, pitch, yaw in [(0.3, -0.4, 1.2), (0.0, 0.0, -2.5), (-0.5, 0.2, 3.0)]:
        q = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat()
        out = Rotation.from_quat(mod.yaw_only(q)).as_euler("xyz")
        assert abs(out[0]) < 1e-9 and abs(out[1]) < 1e-9
        expected = yaw  # R = Rz(yaw) Ry(pitch) Rx(roll): the yaw of the ZYX split
        assert np.isclose(np.angle(np.exp(1j * (out[2] - expected))), 0.0, atol=1e-9)


def test_three_dof_place_is_what_a_3dof_model_outputs():
    """roll = pitch = 0, the expert's yaw, z = place height at the pixel + pick height (as LOVMMModule.act
    without SE(3) heads), and x, y put the carried object's centre over where the expert puts it."""
    from types import SimpleNamespace

    from lovmm import geometry
    from lovmm.sim import poses

    bounds = np.array([[0.0, 1.0], [-0.25, 0.25], [0.1, 0.4]])
    place_h = np.zeros((320, 160), dtype=np.float32)
    place_h[150:170, 70:90] = 0.07  # a raised receptacle floor
    pick_h = np.zeros((320, 160), dtype=np.float32)
    pick_h[40:50, 40:50] = 0.04  # the top of the object, 4 cm above its base
    pick_obs, place_obs = (
        SimpleNamespace(bounds=bounds, height=pick_h),
        SimpleNamespace(bounds=bounds, height=place_h),
    )
    pick_xyz = geometry.pixel_to_xyz((45, 45), pick_h, bounds)
    tilted = np.concatenate([[0.5, 0.0, 0.25], geometry.quat_from_euler(0.4, -0.3, 1.0)])
    obj_in_tool = poses.make_pose([0.003, -0.002, -0.02])
    out = mod.three_dof_place(tilted, obj_in_tool, pick_obs, place_obs, pick_xyz)
    roll, pitch, yaw = geometry.euler_from_quat(out[3:])
    assert abs(roll) < 1e-9 and abs(pitch) < 1e-9 and np.isclose(yaw, 1.0)
    assert np.allclose(poses.multiply(out, obj_in_tool)[:2], poses.multiply(tilted, obj_in_tool)[:2])
    px = geometry.xyz_to_pixel(out[:3], bounds)
    assert place_h[px] == np.float32(0.07)
    assert out[2] == pytest.approx(bounds[2, 0] + 0.07 + 0.04, abs=1e-6)
    # above the workspace's height range: clipped, as act() clips
    place_h[:] = 0.29
    assert mod.three_dof_place(tilted, obj_in_tool, pick_obs, place_obs, pick_xyz)[2] == pytest.approx(
        bounds[2, 1]
    )


def test_bad_arguments_give_one_line_and_exit_2(capsys):
    assert mod.main(["--tasks", "no-such-task", "--seeds", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-task" in err[0] and err[0].startswith("oracle_3dof: error:")
    assert mod.main(["--seeds", "0"]) == 2
    assert "--seeds must be >= 1" in capsys.readouterr().err


def test_tilted_by_turns_about_a_horizontal_axis_by_the_angle():
    rng = np.random.default_rng(0)
    for yaw in (0.0, 1.1, -2.0):
        q = Rotation.from_euler("xyz", [0.0, 0.0, yaw]).as_quat()
        out = mod.tilted_by(q, 6.0, rng)
        up = Rotation.from_quat(out).apply([0.0, 0.0, 1.0])
        assert np.isclose(np.degrees(np.arccos(up[2])), 6.0, atol=1e-6)  # the tilt is the angle
    q = Rotation.from_euler("xyz", [0.2, -0.1, 0.5]).as_quat()
    assert np.allclose(np.abs(mod.tilted_by(q, 0.0, rng)), np.abs(q))


def test_tilt_errors_must_be_degrees(capsys):
    assert mod.main(["--tilt-errors", "3,x", "--seeds", "1"]) == 2
    assert mod.main(["--tilt-errors", "120", "--seeds", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("oracle_3dof: error: --tilt-errors") for e in err)


def test_binned_place_points_the_tool_axis_like_the_expert():
    from lovmm import geometry

    q = geometry.quat_from_euler(0.45, -0.35, 0.3)  # 0.3 rad from the nearest of 8 bins (0)
    axis = geometry.quat_to_matrix(q)[:, 2]
    for tilt, close in (("axis", True), ("euler", False)):
        out = mod.binned_place(q, 8, tilt)
        assert abs(geometry.euler_from_quat(out)[2]) < 1e-9  # the bin's yaw
        assert np.allclose(geometry.quat_to_matrix(out)[:, 2], axis, atol=1e-9) == close
    with pytest.raises(ValueError, match="tilt must be"):
        mod.binned_place(q, 8, "other")


@pytest.mark.parametrize("seed_count", [6])
def test_an_oracle_at_8_bins_seats_tilted_blocks_with_the_heads_targets(seed_count):
    """The targets the SE(3) heads train on solve the tilted-bowl task at the tiny model's 8 yaw bins;
    the exact Euler roll and pitch (the targets before) do not."""
    axis, euler = mod.binned_policies(8)
    task = "carpet-bed-put-block-in-bowl-6dof"
    a, e = mod.score(task, seed_count, axis), mod.score(task, seed_count, euler)
    assert a["episodes"] >= 4 and a["solved"] == a["episodes"]
    assert e["solved"] < a["solved"]
