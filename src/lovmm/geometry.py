"""Workspace geometry shared by the simulator, the data pipeline and the model.

A workspace is observed as a top-down orthographic heightmap of ``IMAGE_SHAPE`` = (320, 160)
pixels (rows, cols) at ``PIXEL_SIZE`` = 3.125 mm: 1.0 m along the workspace's x axis (rows) and
0.5 m along its y axis (cols). ``bounds`` is a (3, 2) array ``[[x0, x1], [y0, y1], [z0, z1]]``
in the *workspace frame*; heights are ``z - z0`` clipped to ``[0, z1 - z0]`` (0.28 m).

Poses are ``(position (3,), quaternion (4,) as x, y, z, w)``, the PyBullet convention.

The robot's own view (paper §3.1, "camera-to-robot calibration"): the observed 1.0 m x 0.5 m
area sits at the fixed offset ``VIEW_OFFSET`` in the mobile base's frame, so where the robot
stands decides what it sees. ``view_frame(base)`` is that area's frame for a base pose
(x, y, yaw); ``base_for_view(centre, yaw)`` is the base pose whose view frame lies there (how a
workspace's canonical standing pose and a map query's standing pose aim the view at a region).
"""

from __future__ import annotations

import math

import numpy as np

IMAGE_SHAPE: tuple[int, int] = (320, 160)
PIXEL_SIZE: float = 0.003125
WORKSPACE_SIZE: tuple[float, float] = (IMAGE_SHAPE[0] * PIXEL_SIZE, IMAGE_SHAPE[1] * PIXEL_SIZE)  # (1.0, 0.5) m
HEIGHT_RANGE: float = 0.28

# Camera-to-robot calibration: the view frame's (x, y, yaw) in the base frame (x ahead, y left).
# Its centre is 0.80 m ahead of the base centre and its x axis (image rows) points to the
# robot's right, so image columns run away from the robot: the near long edge of the area is
# ``VIEW_NEAR`` = 0.55 m ahead of the base centre, the far one 1.05 m.
VIEW_OFFSET: tuple[float, float, float] = (0.80, 0.0, -math.pi / 2)
VIEW_NEAR: float = VIEW_OFFSET[0] - WORKSPACE_SIZE[1] / 2
# The observed region of a piece of furniture starts this far inside the front edge of its surface
# (the scenes' convention, and what a map query's standing pose aims the view at).
REGION_INSET: float = 0.03
# The orthographic camera of the robot's view looks down from this height above the floor.
VIEW_CAMERA_HEIGHT: float = 1.25


def default_bounds(center_xy: tuple[float, float] = (0.5, 0.0), z0: float = 0.0) -> np.ndarray:
    """Bounds of a 1.0 m x 0.5 m workspace centred at ``center_xy`` whose surface is at ``z0``."""
    cx, cy = center_xy
    hx, hy = WORKSPACE_SIZE[0] / 2, WORKSPACE_SIZE[1] / 2
    return np.array([[cx - hx, cx + hx], [cy - hy, cy + hy], [z0, z0 + HEIGHT_RANGE]], dtype=np.float64)


def rect_corners(x: float, y: float, yaw: float, hx: float, hy: float) -> np.ndarray:
    """The four corners (4, 2), in order around it, of a rectangle centred at (x, y), turned by
    ``yaw``, with half-sizes ``hx`` along its turned x axis and ``hy`` across."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + np.array([x, y])


def view_frame(base: np.ndarray | tuple[float, float, float]) -> tuple[float, float, float]:
    """(x, y, yaw) in the world of the robot's view frame for a base pose (x, y, yaw)."""
    x, y, yaw = (float(v) for v in base[:3])
    ox, oy, oyaw = VIEW_OFFSET
    c, s = math.cos(yaw), math.sin(yaw)
    return x + c * ox - s * oy, y + s * ox + c * oy, float(wrap_angle(yaw + oyaw))


def base_for_view(center_xy: np.ndarray | tuple[float, float], view_yaw: float) -> np.ndarray:
    """The base pose (x, y, yaw) whose view frame is centred at ``center_xy`` with x axis at ``view_yaw``."""
    ox, oy, oyaw = VIEW_OFFSET
    yaw = float(wrap_angle(float(view_yaw) - oyaw))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([float(center_xy[0]) - (c * ox - s * oy), float(center_xy[1]) - (s * ox + c * oy), yaw])


def planar_pose(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    """(7,) pose at (x, y, z) with heading ``yaw`` about +z (a base pose (x, y, yaw) as a 3-D pose)."""
    return np.concatenate([[float(x), float(y), float(z)], quat_from_euler(0.0, 0.0, float(yaw))])


def xyz_to_pixel(xyz: np.ndarray, bounds: np.ndarray, pixel_size: float = PIXEL_SIZE) -> tuple[int, int]:
    """World (workspace-frame) position to the (row, col) pixel that contains it."""
    row = int(math.floor((float(xyz[0]) - bounds[0, 0]) / pixel_size))
    col = int(math.floor((float(xyz[1]) - bounds[1, 0]) / pixel_size))
    return row, col


def pixel_to_xyz(
    pixel: tuple[int, int], height: np.ndarray | float, bounds: np.ndarray, pixel_size: float = PIXEL_SIZE
) -> np.ndarray:
    """(row, col) pixel to the position at its centre; ``height`` is a heightmap or a height in metres."""
    row, col = int(pixel[0]), int(pixel[1])
    x = bounds[0, 0] + (row + 0.5) * pixel_size
    y = bounds[1, 0] + (col + 0.5) * pixel_size
    h = float(height[row, col]) if isinstance(height, np.ndarray) else float(height)
    return np.array([x, y, bounds[2, 0] + h], dtype=np.float64)


def in_image(pixel: tuple[int, int], shape: tuple[int, int] = IMAGE_SHAPE) -> bool:
    """Whether a (row, col) pixel lies inside an image of ``shape``."""
    return 0 <= pixel[0] < shape[0] and 0 <= pixel[1] < shape[1]


# --- rotations (quaternions x, y, z, w; extrinsic XYZ Euler = PyBullet's getQuaternionFromEuler) ---


def quat_from_euler(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Quaternion (x, y, z, w) of extrinsic X-Y-Z rotations, as ``p.getQuaternionFromEuler``."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return np.array(
        [
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
            cr * cp * cy + sr * sp * sy,
        ]
    )


def euler_from_quat(q: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of a quaternion (x, y, z, w), as ``p.getEulerFromQuaternion``."""
    x, y, z, w = (float(v) for v in q)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    sinp = max(-1.0, min(1.0, 2 * (w * y - z * x)))
    pitch = math.asin(sinp)
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (x, y, z, w)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_inverse(q: np.ndarray) -> np.ndarray:
    """Inverse of a unit quaternion (x, y, z, w)."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (x, y, z, w)."""
    x, y, z, w = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def relative_rotation(place_quat: np.ndarray, pick_quat: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw) of ``R_place R_pick^-1``: the turn the carried object makes between pick and place.

    A suction pick holds the object rigidly, so it ends at ``R_place R_pick^-1 R_object``. A model
    that picks with the identity orientation must output exactly this rotation as its place pose;
    ``place yaw - pick yaw`` with the place's own roll and pitch is the same only when the pick
    has no yaw or the place no tilt.
    """
    return euler_from_quat(quat_multiply(np.asarray(place_quat, dtype=np.float64), quat_inverse(np.asarray(pick_quat, dtype=np.float64))))


def tilt_at_yaw(roll, pitch, yaw, at_yaw, xp=np):
    """Roll and pitch that, composed with ``at_yaw`` (``Rz(at_yaw) Ry(pitch') Rx(roll')``), point the tool
    axis where ``Rz(yaw) Ry(pitch) Rx(roll)`` points it.

    A model whose yaw comes from k bins places at ``Rz(bin yaw) Ry Rx``: with the exact Euler roll
    and pitch, the tilt's direction turns with the bin's yaw error (up to 22.5 degrees at k = 8,
    which jams a block in a 30-degree tilted bowl). With these, only the spin about the tool axis
    is off by the bin error, as it is for a 3-DoF place. ``xp`` is ``numpy`` or ``torch`` (elementwise
    on arrays or tensors of one shape).
    """
    d = yaw - at_yaw
    a = xp.cos(roll) * xp.sin(pitch)  # tool axis Ry Rx e_z = (cos r sin p, -sin r, cos r cos p)
    b = -xp.sin(roll)
    vx = xp.cos(d) * a - xp.sin(d) * b
    vy = xp.sin(d) * a + xp.cos(d) * b
    vz = xp.cos(roll) * xp.cos(pitch)
    return -xp.arcsin(xp.clip(vy, -1.0, 1.0)), xp.arctan2(vx, vz)


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def yaw_to_bin(yaw: float, n_rotations: int) -> int:
    """Index of the nearest of ``n_rotations`` yaw bins spanning [0, 2 pi)."""
    return int(round((float(yaw) % (2 * np.pi)) / (2 * np.pi / n_rotations))) % n_rotations


def bin_to_yaw(index: int, n_rotations: int) -> float:
    """Yaw in radians of a rotation bin, in [0, 2 pi)."""
    return (int(index) % n_rotations) * 2 * np.pi / n_rotations
