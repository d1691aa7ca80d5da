"""A robot-height pinhole RGB-D camera: rendering frames with poses and back-projecting them.

Camera frame convention (OpenCV): x right, y down, z forward (the viewing direction). A camera
pose is ``(position (3,), quaternion x, y, z, w)`` of that frame in the world.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from lovmm.core.stdio import quiet_stdio

with quiet_stdio():  # PyBullet prints a build banner on import
    import pybullet as p

from lovmm.geometry import quat_from_euler


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics and depth range of the mapping camera (square pixels)."""

    width: int = 160
    height: int = 120
    fov_y_deg: float = 60.0
    near: float = 0.05
    far: float = 8.0

    @property
    def fy(self) -> float:
        """Focal length in pixels (both axes)."""
        return self.height / 2 / math.tan(math.radians(self.fov_y_deg) / 2)

    @property
    def intrinsics(self) -> np.ndarray:
        """(3, 3) K matrix; pixel (u, v) centres are at u + 0.5, v + 0.5."""
        f = self.fy
        return np.array([[f, 0, self.width / 2], [0, f, self.height / 2], [0, 0, 1.0]])

    @property
    def fov_x_deg(self) -> float:
        """Horizontal field of view."""
        return math.degrees(2 * math.atan(self.width / 2 / self.fy))

    def projection_matrix(self) -> list[float]:
        """PyBullet (OpenGL) projection matrix for these intrinsics."""
        return p.computeProjectionMatrixFOV(self.fov_y_deg, self.width / self.height, self.near, self.far)


@dataclass
class Frame:
    """One RGB-D(-segmentation) frame and the world pose of the camera that took it."""

    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32 metres along the optical axis; inf where nothing was hit
    segmentation: np.ndarray  # (H, W) int32 PyBullet segmentation (uid, or uid + (link+1) << 24); -1 none
    pose: np.ndarray  # (7,) camera pose (OpenCV camera frame) in the world
    camera: PinholeCamera


def camera_pose(position: np.ndarray, yaw: float, pitch_down: float) -> np.ndarray:
    """Pose of a camera at ``position`` looking along ``yaw`` and tilted down by ``pitch_down`` rad."""
    # world-from-camera rotation: columns are the camera x (right), y (down), z (forward) axes
    fwd = np.array([math.cos(pitch_down) * math.cos(yaw), math.cos(pitch_down) * math.sin(yaw), -math.sin(pitch_down)])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.cross(fwd, right)
    rot = np.stack([right, down, fwd], axis=1)
    return np.concatenate([np.asarray(position, dtype=np.float64), _quat_from_matrix(rot)])


def _quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Quaternion (x, y, z, w) of a rotation matrix."""
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    q = np.asarray(q)
    return q / np.linalg.norm(q)


def rotation_matrix(quat: np.ndarray) -> np.ndarray:
    """(3, 3) rotation matrix of a quaternion (x, y, z, w)."""
    return np.asarray(p.getMatrixFromQuaternion([float(v) for v in quat])).reshape(3, 3)


def render_frame(client: int, pose: np.ndarray, camera: PinholeCamera, link_segmentation: bool = False) -> Frame:
    """Render colour, metric depth and segmentation from the camera at ``pose``."""
    pos = np.asarray(pose[:3], dtype=np.float64)
    rot = rotation_matrix(pose[3:])
    fwd, down = rot[:, 2], rot[:, 1]
    view = p.computeViewMatrix(pos.tolist(), (pos + fwd).tolist(), (-down).tolist())
    flags = p.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX if link_segmentation else 0
    _, _, rgba, zbuf, seg = p.getCameraImage(
        camera.width,
        camera.height,
        view,
        camera.projection_matrix(),
        renderer=p.ER_TINY_RENDERER,
        flags=flags,
        physicsClientId=client,
    )
    rgba = np.asarray(rgba, dtype=np.uint8).reshape(camera.height, camera.width, 4)
    zbuf = np.asarray(zbuf, dtype=np.float64).reshape(camera.height, camera.width)
    n, f = camera.near, camera.far
    depth = (f * n / (f - (f - n) * zbuf)).astype(np.float32)
    seg = np.asarray(seg, dtype=np.int32).reshape(camera.height, camera.width)
    depth[(zbuf >= 1.0 - 1e-7) | (seg < 0)] = np.inf
    return Frame(rgb=rgba[..., :3].copy(), depth=depth, segmentation=seg, pose=np.asarray(pose, dtype=np.float64), camera=camera)


def backproject(frame: Frame, max_depth: float = np.inf) -> tuple[np.ndarray, np.ndarray]:
    """World points (N, 3) of the valid pixels and the (N,) flat pixel indices they came from."""
    cam = frame.camera
    valid = np.isfinite(frame.depth) & (frame.depth <= max_depth)
    flat = np.flatnonzero(valid.reshape(-1))
    v, u = np.divmod(flat, cam.width)
    z = frame.depth.reshape(-1)[flat].astype(np.float64)
    k = cam.intrinsics
    x = (u + 0.5 - k[0, 2]) / k[0, 0] * z
    y = (v + 0.5 - k[1, 2]) / k[1, 1] * z
    pts_cam = np.stack([x, y, z], axis=1)
    rot = rotation_matrix(frame.pose[3:])
    return pts_cam @ rot.T + frame.pose[:3], flat


def coverage_positions(
    client: int,
    floor_bounds: np.ndarray,
    floor_ids: tuple[int, ...],
    spacing: float = 1.0,
    clearance: float = 0.3,
    camera_height: float = 1.0,
) -> np.ndarray:
    """(n, 2) free floor positions on a ``spacing`` grid, at least ``clearance`` from anything.

    A position is free when a vertical ray from above hits only the floor and horizontal rays
    at camera height and near the floor hit nothing within ``clearance``.
    """
    (x0, x1), (y0, y1) = floor_bounds
    xs = np.arange(x0 + spacing / 2, x1, spacing)
    ys = np.arange(y0 + spacing / 2, y1, spacing)
    cand = np.array([(x, y) for x in xs for y in ys], dtype=np.float64).reshape(-1, 2)
    if not len(cand):
        return cand
    floor = set(floor_ids)
    top = 5.0
    froms = [(x, y, top) for x, y in cand]
    tos = [(x, y, -0.5) for x, y in cand]
    hits = p.rayTestBatch(froms, tos, physicsClientId=client)
    on_floor = np.array([h[0] in floor for h in hits])
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    keep = []
    for i, (x, y) in enumerate(cand):
        if not on_floor[i]:
            continue
        rf, rt = [], []
        for z in (0.15, camera_height):
            for a in angles:
                rf.append((x, y, z))
                rt.append((x + clearance * math.cos(a), y + clearance * math.sin(a), z))
        near = p.rayTestBatch(rf, rt, physicsClientId=client)
        if all(h[0] < 0 or h[0] in floor for h in near):
            keep.append(i)
    return cand[keep]


def coverage_poses(
    positions: np.ndarray, camera_height: float = 1.0, n_yaws: int = 8, pitch_down_deg: float = 30.0
) -> Iterator[np.ndarray]:
    """Camera poses turning on the spot through ``n_yaws`` headings at every position."""
    for i, (x, y) in enumerate(positions):
        offset = (i % 2) * math.pi / n_yaws  # stagger headings between neighbours for overlap
        for k in range(n_yaws):
            yield camera_pose(np.array([x, y, camera_height]), offset + 2 * math.pi * k / n_yaws, math.radians(pitch_down_deg))


def poses_along_path(
    path: np.ndarray, camera_height: float = 1.0, pitch_down_deg: float = 30.0, n_yaws: int = 1
) -> list[np.ndarray]:
    """Camera poses along a driven path of (x, y) or (x, y, yaw) rows.

    Without yaws the camera looks along the direction of travel; ``n_yaws`` > 1 adds evenly
    spaced extra headings at every waypoint (turning on the spot).
    """
    pts = np.asarray(path, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or not len(pts):
        raise ValueError(f"a camera path is an (n, 2) or (n, 3) array of x, y[, yaw], got shape {pts.shape}")
    if pts.shape[1] == 2:
        d = np.diff(pts, axis=0, append=pts[-1:] + (pts[-1:] - pts[-2:-1] if len(pts) > 1 else [[1.0, 0.0]]))
        yaws = np.arctan2(d[:, 1], d[:, 0])
    else:
        yaws = pts[:, 2]
    out = []
    for (x, y), yaw in zip(pts[:, :2], yaws):
        for k in range(n_yaws):
            out.append(camera_pose(np.array([x, y, camera_height]), yaw + 2 * math.pi * k / n_yaws,
                                   math.radians(pitch_down_deg)))
    return out


def base_pose(x: float, y: float, yaw: float) -> np.ndarray:
    """(7,) planar pose of a robot base at (x, y) with heading ``yaw`` (z = 0)."""
    return np.concatenate([[x, y, 0.0], quat_from_euler(0.0, 0.0, yaw)])
