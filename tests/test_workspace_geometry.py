"""Workspace geometry: pixel <-> position and rotations agree with PyBullet."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from lovmm import geometry as g


def test_pixel_round_trip_and_extent():
    b = g.default_bounds((0.5, 0.0), z0=0.3)
    assert np.allclose(b[:, 1] - b[:, 0], [1.0, 0.5, g.HEIGHT_RANGE])
    for px in [(0, 0), (319, 159), (100, 37)]:
        xyz = g.pixel_to_xyz(px, 0.05, b)
        assert g.xyz_to_pixel(xyz, b) == px
        assert xyz[2] == pytest.approx(0.35)
    assert g.in_image((319, 159)) and not g.in_image((320, 0)) and not g.in_image((0, -1))


@pytest.mark.parametrize("rpy", [(0.1, 0.2, 0.3), (-0.5, 0.4, 2.9), (0.0, 0.0, -1.2)])
def test_quaternions_match_pybullet(rpy):
    q = g.quat_from_euler(*rpy)
    assert np.allclose(q, p.getQuaternionFromEuler(rpy), atol=1e-9)
    assert np.allclose(g.euler_from_quat(q), p.getEulerFromQuaternion(q), atol=1e-9)
    m = np.array(p.getMatrixFromQuaternion(q)).reshape(3, 3)
    assert np.allclose(g.quat_to_matrix(q), m, atol=1e-9)
    qi = g.quat_multiply(q, g.quat_inverse(q))
    assert np.allclose(qi, [0, 0, 0, 1], atol=1e-9)


def test_quat_multiply_matches_pybullet():
    a, b = g.quat_from_euler(0.3, -0.2, 1.0), g.quat_from_euler(-0.1, 0.5, -2.0)
    _, ref = p.multiplyTransforms([0, 0, 0], a, [0, 0, 0], b)
    assert np.allclose(g.quat_multiply(a, b), ref, atol=1e-9)


def test_yaw_bins():
    assert g.yaw_to_bin(0.0, 36) == 0
    assert g.yaw_to_bin(2 * np.pi - 1e-6, 36) == 0
    assert g.yaw_to_bin(np.pi, 36) == 18
    assert g.bin_to_yaw(9, 36) == pytest.approx(np.pi / 2)
    assert g.yaw_to_bin(-np.pi / 2, 36) == 27


def _axis(roll, pitch, yaw):
    return g.quat_to_matrix(g.quat_from_euler(float(roll), float(pitch), float(yaw)))[:, 2]


@pytest.mark.parametrize("seed", range(5))
def test_tilt_at_yaw_keeps_the_tool_axis(seed):
    rng = np.random.default_rng(seed)
    roll, pitch = rng.uniform(-0.6, 0.6, 2)
    yaw = rng.uniform(0, 2 * np.pi)
    at = yaw + rng.uniform(-0.4, 0.4)  # a yaw bin's centre near the exact yaw
    r2, p2 = g.tilt_at_yaw(roll, pitch, yaw, at)
    np.testing.assert_allclose(_axis(r2, p2, at), _axis(roll, pitch, yaw), atol=1e-9)
    # the exact Euler roll and pitch at the bin's yaw point the axis elsewhere
    assert np.abs(_axis(roll, pitch, at) - _axis(roll, pitch, yaw)).max() > 1e-3
    # at the exact yaw it is the identity; the torch version agrees
    np.testing.assert_allclose(g.tilt_at_yaw(roll, pitch, yaw, yaw), (roll, pitch), atol=1e-12)
    import torch

    t = g.tilt_at_yaw(*(torch.tensor([v], dtype=torch.float64) for v in (roll, pitch, yaw, at)), xp=torch)
    np.testing.assert_allclose([float(t[0]), float(t[1])], [r2, p2], atol=1e-9)


def test_relative_rotation_is_place_times_inverse_pick():
    pick, place = g.quat_from_euler(0.0, 0.0, 0.7), g.quat_from_euler(0.3, -0.2, 2.0)
    rel = g.relative_rotation(place, pick)
    np.testing.assert_allclose(
        g.quat_to_matrix(g.quat_from_euler(*rel)), g.quat_to_matrix(place) @ g.quat_to_matrix(pick).T, atol=1e-9
    )
