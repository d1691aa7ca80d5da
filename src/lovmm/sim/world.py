"""The PyBullet world: a DIRECT-mode client, deterministic physics, bodies and rendering.

Determinism: a fresh client per episode, a fixed time step, no wall-clock anywhere and the
same sequence of calls for the same seed, so the same task, split and seed give the same
bytes. Rendering uses PyBullet's built-in TinyRenderer; ``LOVMM_RENDERER=egl`` (or ``renderer="egl"``)
switches to the EGL plugin (OpenGL, GPU when present), which pays a context per world. (With
Mesa's EGL, import torch *before* the first EGL world: importing it afterwards crashes in Mesa.
The task registry's plugin loading does that import first in normal use.)

A workspace observation is one orthographic top-down render whose pixels are exactly the
heightmap cells (320 x 160 at 3.125 mm): the depth buffer of an orthographic camera is linear,
so heights need no unprojection or rasterisation, and one render per observation suffices.
"""

from __future__ import annotations

import contextlib
import os
import time
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.core.observation import Observation
from lovmm.core.stdio import quiet_stdio as _quiet_stdout
from lovmm.errors import LovmmError
from lovmm.sim import poses
from lovmm.sim.workspace import Workspace

TIME_STEP = 1.0 / 240.0
# A body whose origin is this far below the world's z = 0 (every floor's and table's top is at or
# above it) has fallen out of the world, through a floor it was pushed into: it is frozen where it
# is and no longer counts for ``World.settle`` (it would fall forever and hold every settle to its cap).
FALLEN_Z = -0.5
_CAMERA_CLEARANCE = 0.02  # camera plane above the top of the workspace box (m)


class SimError(LovmmError, RuntimeError):
    """The simulator could not do what was asked (bad asset, failed connection...)."""


@dataclass
class SimObject:
    """A body in the world with what tasks, oracles and metrics need to know about it."""

    body: int
    name: str  # language name, e.g. "red block", "rubber duck"
    kind: str  # block, bowl, box, shape, google, kit, hole, plate, ...
    color: str | None = None
    shape: str | None = None
    size: np.ndarray = field(default_factory=lambda: np.zeros(3))  # extents in its own frame at rest (m)
    volume: float = 0.0  # m^3, for volume-based TSR
    symmetry: float = 2 * np.pi  # rotational symmetry about its z (0: any yaw)
    graspable: bool = True
    fixed: bool = False
    bottom: float = 0.0  # distance from the body origin down to its lowest point, at rest (m)
    inner: np.ndarray | None = None  # containers: interior half-extents (x, y) or (r, r), and wall height
    attrs: dict = field(default_factory=dict)


class World:
    """One PyBullet DIRECT client with deterministic settings, an object table and renderers."""

    def __init__(self, renderer: str | None = None) -> None:
        choice = (renderer or os.environ.get("LOVMM_RENDERER", "auto")).lower()
        if choice not in ("auto", "egl", "tiny"):
            raise SimError(f"unknown renderer '{choice}'; choose auto, egl or tiny (LOVMM_RENDERER)")
        with _quiet_stdout():
            self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise SimError("could not start a PyBullet DIRECT client")
        self.cid = self.client
        p.resetSimulation(physicsClientId=self.cid)
        p.setPhysicsEngineParameter(
            fixedTimeStep=TIME_STEP, numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=self.cid
        )
        p.setGravity(0, 0, -9.8, physicsClientId=self.cid)
        self._egl_plugin = -1
        self.renderer_name = "tiny"
        self._renderer = p.ER_TINY_RENDERER
        if choice == "egl":
            # Opt-in: creating an EGL context per world costs ~0.1-1 s on software GL, more than
            # a whole episode of TinyRenderer heightmaps (one 320 x 160 render is ~8 ms either way).
            self._try_egl(required=True)
        self.objects: dict[int, SimObject] = {}
        self.fallen: set[int] = set()  # bodies frozen below FALLEN_Z
        self.n_renders = 0
        self.n_physics_steps = 0
        self.render_seconds = 0.0  # profiling only; never feeds back into the simulation

    def _try_egl(self, required: bool) -> None:
        try:
            import pkgutil

            # Mesa's EGL and triton (torch's GPU compiler) each load an LLVM: importing triton after
            # the first EGL context crashes the process (seen when a later import pulled it in), so
            # it is imported first where it is installed. A no-op without it.
            with contextlib.suppress(ImportError):
                import triton  # noqa: F401

            loader = pkgutil.get_loader("eglRenderer")
            if loader is None:
                raise SimError("pybullet's eglRenderer module is not installed")
            with _quiet_stdout():
                plugin = p.loadPlugin(loader.get_filename(), "_eglRendererPlugin", physicsClientId=self.cid)
            if plugin < 0:
                raise SimError("the EGL renderer plugin did not load")
            self._egl_plugin = plugin
            self.renderer_name = "egl"
            self._renderer = p.ER_BULLET_HARDWARE_OPENGL
        except Exception as exc:  # noqa: BLE001 (EGL is optional; any failure means "not available")
            if required:
                raise SimError(f"LOVMM_RENDERER=egl but EGL is unavailable: {exc}") from None

    # -- bodies ---------------------------------------------------------------------
    def add(self, obj: SimObject) -> SimObject:
        """Register a body created in this world."""
        self.objects[obj.body] = obj
        return obj

    def pose(self, body: int) -> np.ndarray:
        """World pose (7,) of a body's base frame."""
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=self.cid)
        return poses.make_pose(pos, orn)

    def set_pose(self, body: int, pose: np.ndarray) -> None:
        """Teleport a body and zero its velocity."""
        p.resetBasePositionAndOrientation(body, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=self.cid)
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)

    def dynamic_bodies(self) -> list[int]:
        """Bodies that physics moves (not fixed, not fallen out of the world)."""
        return [b for b, o in self.objects.items() if not o.fixed and b not in self.fallen]

    def _freeze_if_fallen(self, body: int) -> bool:
        """Freeze ``body`` where it is (mass 0, at rest) when it is below ``FALLEN_Z``; whether it was."""
        if p.getBasePositionAndOrientation(body, physicsClientId=self.cid)[0][2] >= FALLEN_Z:
            return False
        p.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0], physicsClientId=self.cid)
        p.changeDynamics(body, -1, mass=0.0, physicsClientId=self.cid)
        self.fallen.add(body)
        return True

    def graspable_bodies(self) -> set[int]:
        """Bodies the suction may pick (graspable and not fixed)."""
        return {b for b, o in self.objects.items() if o.graspable and not o.fixed}

    # -- physics --------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        """Advance physics by ``n`` fixed steps."""
        for _ in range(n):
            p.stepSimulation(physicsClientId=self.cid)
        self.n_physics_steps += n

    def settle(self, min_steps: int = 24, max_steps: int = 480, check_every: int = 12) -> int:
        """Step until every dynamic body is at rest (or ``max_steps``); returns the steps taken.

        A body that falls out of the world (``FALLEN_Z``) is frozen and no longer waited for.
        """
        bodies = self.dynamic_bodies()
        taken = 0
        self.step(min_steps)
        taken += min_steps
        while taken < max_steps:
            moving = False
            for b in bodies:
                if b in self.fallen or self._freeze_if_fallen(b):
                    continue
                lin, ang = p.getBaseVelocity(b, physicsClientId=self.cid)
                if np.linalg.norm(lin) > 2e-3 or np.linalg.norm(ang) > 2e-2:
                    moving = True
                    break
            if not moving:
                break
            self.step(check_every)
            taken += check_every
        return taken

    # -- rendering ------------------------------------------------------------------
    def _render_ortho(self, ws: Workspace, z_lo: float, z_hi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One top-down orthographic render of ``ws``'s x-y bounds between heights ``z_lo`` and ``z_hi``
        of its frame: RGB, the height above ``z_lo`` of what each pixel sees (unclipped) and the
        segmentation (body id, -1 none)."""
        b = ws.bounds
        rows = int(round((b[0, 1] - b[0, 0]) / geometry.PIXEL_SIZE))
        cols = int(round((b[1, 1] - b[1, 0]) / geometry.PIXEL_SIZE))
        cx, cy = (b[0, 0] + b[0, 1]) / 2, (b[1, 0] + b[1, 1]) / 2
        z_top = z_hi + _CAMERA_CLEARANCE
        near, far = 0.01, z_top - z_lo + 0.05
        eye = ws.point_to_world(np.array([cx, cy, z_top]))
        target = ws.point_to_world(np.array([cx, cy, z_lo - 1.0]))
        # Image "up" is -x so that rows run along +x and columns along +y of the workspace.
        up = poses.rotate(ws.pose[3:], np.array([-1.0, 0.0, 0.0]))
        view = p.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist(), physicsClientId=self.cid)
        hw, hh = (b[1, 1] - b[1, 0]) / 2, (b[0, 1] - b[0, 0]) / 2
        proj = _orthographic(-hw, hw, -hh, hh, near, far, tiny=self.renderer_name == "tiny")
        t0 = time.perf_counter()
        with _quiet_stdout() if self.renderer_name == "egl" else contextlib.nullcontext():
            _, _, rgba, depth, seg = p.getCameraImage(
                cols, rows, view, proj, shadow=0, renderer=self._renderer, physicsClientId=self.cid
            )
        self.n_renders += 1
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(rows, cols, 4)
        self.render_seconds += time.perf_counter() - t0
        depth = np.asarray(depth, dtype=np.float64).reshape(rows, cols)
        seg = np.asarray(seg, dtype=np.int32).reshape(rows, cols)
        if self.renderer_name == "tiny":  # see _orthographic: TinyRenderer reports depth perspective-style
            dist = 1.0 / (1.0 / near - depth * (1.0 / near - 1.0 / far))
        else:  # OpenGL orthographic depth buffers are linear
            dist = near + depth * (far - near)
        return np.ascontiguousarray(rgba[..., :3]), z_top - dist - z_lo, seg

    def render_workspace(self, ws: Workspace) -> tuple[Observation, np.ndarray]:
        """Top-down orthographic RGB-D heightmap of ``ws`` and its segmentation (body id, -1 none)."""
        b = ws.bounds
        color, height, seg = self._render_ortho(ws, b[2, 0], b[2, 1])
        height = np.clip(height, 0.0, b[2, 1] - b[2, 0]).astype(np.float32)
        return Observation(color=color, height=height, bounds=b.copy()), seg

    def render_view(self, base: np.ndarray) -> tuple[Observation, np.ndarray, Workspace]:
        """The robot's own view from a base pose (x, y, yaw): its observation, segmentation and frame.

        The calibrated area (``geometry.view_frame``) is rendered top-down from
        ``geometry.VIEW_CAMERA_HEIGHT`` down to the floor; the surface the view rests on is found in
        the depth (``support_height``), and the heightmap is measured from it, as on the tabletop.
        The returned ``Workspace`` ("view": that area, its surface at z 0) is the frame the
        observation's pixels and the poses chosen on it are in.
        """
        vx, vy, vyaw = geometry.view_frame(base)
        floor_frame = Workspace("view", poses.make_pose([vx, vy, 0.0], poses.yaw_quat(vyaw)))
        color, height, seg = self._render_ortho(floor_frame, -0.02, geometry.VIEW_CAMERA_HEIGHT)
        height = height - 0.02  # above the floor
        z0 = support_height(height)
        frame = Workspace("view", poses.make_pose([vx, vy, z0], poses.yaw_quat(vyaw)))
        rel = np.clip(height - z0, 0.0, geometry.HEIGHT_RANGE).astype(np.float32)
        return Observation(color=color, height=rel, bounds=frame.bounds.copy()), seg, frame

    def render_scene(self, width: int = 640, height: int = 480, focus: np.ndarray | None = None) -> np.ndarray:
        """A perspective colour image of the whole scene (for debugging and previews)."""
        target = np.zeros(3) if focus is None else np.asarray(focus, dtype=np.float64)
        view = p.computeViewMatrixFromYawPitchRoll(target.tolist(), 2.4, 45, -50, 0, 2, physicsClientId=self.cid)
        proj = p.computeProjectionMatrixFOV(55, width / height, 0.05, 20, physicsClientId=self.cid)
        _, _, rgba, _, _ = p.getCameraImage(
            width, height, view, proj, shadow=0, renderer=self._renderer, physicsClientId=self.cid
        )
        self.n_renders += 1
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[..., :3].copy()

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if self.client is None:
            return
        try:
            with _quiet_stdout():
                if self._egl_plugin >= 0:
                    p.unloadPlugin(self._egl_plugin, physicsClientId=self.cid)
                p.disconnect(physicsClientId=self.cid)
        except p.error:
            pass
        self.client = None

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def support_height(height: np.ndarray, bin_size: float = 0.01) -> float:
    """The height of the surface a view rests on: the fullest ``bin_size`` height bin of the
    pixels, refined to the median of the heights within a bin of its centre (objects cover
    less of a workspace than its surface does, so they do not move it)."""
    h = np.asarray(height, dtype=np.float64).ravel()
    idx = np.floor((h - h.min()) / bin_size).astype(np.int64)
    mode = int(np.argmax(np.bincount(idx)))
    centre = h.min() + (mode + 0.5) * bin_size
    return float(np.median(h[np.abs(h - centre) <= bin_size]))


def _orthographic(
    left: float, right: float, bottom: float, top: float, near: float, far: float, tiny: bool = False
) -> list[float]:
    """Column-major orthographic projection matrix (what getCameraImage expects).

    TinyRenderer rasterises x, y with any matrix but derives its near/far clip planes and its
    depth encoding from the z row as if the matrix were a perspective one; with ``tiny`` the z
    row is the perspective one for (near, far), so clipping is right and depth decodes as
    1 / (1/near - b (1/near - 1/far)).
    """
    m = np.zeros((4, 4))
    m[0, 0] = 2 / (right - left)
    m[1, 1] = 2 / (top - bottom)
    m[2, 2] = -2 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    m[3, 3] = 1.0
    if tiny:
        m[2, 2] = -(far + near) / (far - near)
        m[2, 3] = -2 * far * near / (far - near)
    return m.T.reshape(-1).tolist()
