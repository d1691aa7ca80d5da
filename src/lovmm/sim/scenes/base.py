"""Household scenes: rooms, furniture and the named workspaces the robot works on.

A scene is a registered ``HouseholdScene`` subclass (``@SCENES.register("bedroom-a")``) whose
``furnish`` method lays out rooms, walls with doorways and furniture through a
``SceneBuilder``. ``HouseholdScene.build(client)`` creates the bodies in a PyBullet client and
returns a ``SceneLayout``: everything the map builder, the planners, the tasks and the
ground-truth navigation need (per-body semantic categories, the floor extent, the workspaces
with their world frames and a free standing pose in front of each).

Workspace frames sit at the centre of the observed region, on its surface, like the simulator's
``Workspace`` default: bounds x in [-0.5, 0.5] m (image rows), y in [-0.25, 0.25] m (image
cols), z from the surface up 0.28 m. The robot stands beside the long side of the region
(frame -y side), facing it (frame +y): a workspace's canonical standing pose is the base pose
whose calibrated view (``lovmm.geometry.VIEW_OFFSET``) is exactly the region, so the tabletop
version of a task (the robot placed there) observes the region in the workspace's own frame.
A workspace is defined once, here: furniture, textures, size and canonical standing pose.

To add a home: subclass ``HouseholdScene``, implement ``furnish``, register it in ``SCENES``
(in your own package, found through the ``lovmm.plugins`` entry point).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.errors import LovmmError
from lovmm.sim.workspace import Workspace

WALL_HEIGHT = 2.4
WALL_THICKNESS = 0.1
DOOR_WIDTH = 1.3
# Distance from the workspace's near long edge to the robot base centre at its canonical
# standing pose (the calibrated view's near edge: ``geometry.VIEW_NEAR``).
STAND_OFFSET = geometry.VIEW_NEAR
# A base pose observes a workspace when its calibrated view covers at least this share of the region.
OBSERVE_COVERAGE = 0.5

# Categories the map treats as traversable ground rather than obstacles.
GROUND_CATEGORIES = ("floor", "doorway")


class SceneError(LovmmError, ValueError):
    """A scene that cannot be built or a workspace it does not have."""


@dataclass
class SceneWorkspace:
    """One named workspace of a scene: its phrase, world frame, region and standing pose."""

    name: str  # canonical workspace phrase, e.g. "bedroom sofa"
    category: str  # semantic category of the body that carries it (what the map labels)
    room: str
    pose: np.ndarray  # (7,) world pose of the workspace frame (surface height at z)
    bounds: np.ndarray  # (3, 2) observed region in the workspace frame
    standing_pose: np.ndarray  # (3,) x, y, yaw of a free base pose that observes the region
    surface: str = "flat"  # flat | textured | uneven
    body_ids: tuple[int, ...] = ()
    texture: str | None = None  # the pattern of a flat surface (``textures.TEXTURES``), e.g. "woven carpet"

    def to_world(self, local: np.ndarray) -> np.ndarray:
        """A point in the workspace frame to world coordinates."""
        rot = geometry.quat_to_matrix(self.pose[3:])
        return self.pose[:3] + rot @ np.asarray(local, dtype=np.float64)

    def to_local(self, world: np.ndarray) -> np.ndarray:
        """A world point to the workspace frame."""
        rot = geometry.quat_to_matrix(self.pose[3:])
        return rot.T @ (np.asarray(world, dtype=np.float64) - self.pose[:3])

    def corners_world(self) -> np.ndarray:
        """(4, 2) world xy of the region's corners."""
        b = self.bounds
        pts = [(b[0, i], b[1, j], 0.0) for i, j in ((0, 0), (1, 0), (1, 1), (0, 1))]
        return np.array([self.to_world(q)[:2] for q in pts])

    def center_world(self) -> np.ndarray:
        """World xyz of the region's centre on the surface."""
        b = self.bounds
        return self.to_world(np.array([b[0].mean(), b[1].mean(), b[2, 0]]))

    def contains_xy(self, world_xy: np.ndarray, margin: float = 0.0) -> bool:
        """Whether a world xy point lies inside the region (grown by ``margin``)."""
        q = self.to_local(np.array([world_xy[0], world_xy[1], self.pose[2]]))
        b = self.bounds
        return bool(b[0, 0] - margin <= q[0] <= b[0, 1] + margin and b[1, 0] - margin <= q[1] <= b[1, 1] + margin)

    def contains_xy_many(self, world_xy: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """``contains_xy`` of each row of ``world_xy`` ((N, 2)), as one (N,) bool array."""
        xy = np.asarray(world_xy, dtype=np.float64).reshape(-1, 2)
        rot = geometry.quat_to_matrix(self.pose[3:])
        d = np.stack([xy[:, 0] - self.pose[0], xy[:, 1] - self.pose[1], np.zeros(len(xy))], axis=1)
        q = d @ rot  # rows of rot.T @ d
        b = self.bounds
        return ((b[0, 0] - margin <= q[:, 0]) & (q[:, 0] <= b[0, 1] + margin)
                & (b[1, 0] - margin <= q[:, 1]) & (q[:, 1] <= b[1, 1] + margin))

    def view_coverage(self, base_pose: np.ndarray) -> float:
        """Share of the region inside the robot's calibrated view from a base pose (x, y, yaw).

        1.0 at the canonical standing pose; a robot that stopped 20 cm short sees 60 % of it.
        """
        b = self.bounds
        n_x, n_y = 40, 20
        lx = b[0, 0] + (np.arange(n_x) + 0.5) * (b[0, 1] - b[0, 0]) / n_x
        ly = b[1, 0] + (np.arange(n_y) + 0.5) * (b[1, 1] - b[1, 0]) / n_y
        gx, gy = np.meshgrid(lx, ly, indexing="ij")
        rot = geometry.quat_to_matrix(self.pose[3:])[:2, :2]
        pts = self.pose[:2] + np.stack([gx.ravel(), gy.ravel()], axis=1) @ rot.T
        vx, vy, vyaw = geometry.view_frame(base_pose)
        rel = pts - (vx, vy)
        c, s = math.cos(vyaw), math.sin(vyaw)
        u, v = rel @ (c, s), rel @ (-s, c)
        hx, hy = geometry.WORKSPACE_SIZE[0] / 2, geometry.WORKSPACE_SIZE[1] / 2
        return float(np.mean((np.abs(u) <= hx) & (np.abs(v) <= hy)))

    def observed_from(self, base_pose: np.ndarray) -> bool:
        """Whether the robot's calibrated view from a base pose (x, y, yaw) covers most of the region."""
        return self.view_coverage(base_pose) >= OBSERVE_COVERAGE

    def as_workspace(self) -> Workspace:
        """This workspace as the simulator's ``Workspace`` (name, world pose, bounds)."""
        return Workspace(self.name, self.pose.copy(), self.bounds.copy())


@dataclass
class Room:
    """An axis-aligned room: its name and floor extent [[x0, x1], [y0, y1]]."""

    name: str
    extent: np.ndarray


@dataclass
class SceneLayout:
    """What a built scene exposes to tasks, maps, planners and the agent."""

    name: str
    client: int
    rooms: list[Room]
    categories: dict[int, str]  # body id -> semantic category (walls and floor included)
    workspaces: dict[str, SceneWorkspace]  # by canonical phrase
    floor_extent: np.ndarray  # (2, 2) [[x0, x1], [y0, y1]] of the whole walkable floor
    obstacle_ids: set[int] = field(default_factory=set)  # bodies the base must not touch
    seen: bool = True

    @property
    def floor_bounds(self) -> np.ndarray:
        """The walkable floor extent (the map's extent), as the map builder names it."""
        return self.floor_extent

    @property
    def floor_ids(self) -> tuple[int, ...]:
        """Bodies the robot drives on: floor slabs, carpets and floor-level workspace mats."""
        return tuple(sorted(b for b in self.categories if b not in self.obstacle_ids))

    @property
    def workspace_names(self) -> tuple[str, ...]:
        """The workspace phrases of the scene."""
        return tuple(self.workspaces)

    @property
    def workspace_categories(self) -> list[str]:
        """Semantic categories that carry workspaces, in scene order."""
        return list(dict.fromkeys(ws.category for ws in self.workspaces.values()))

    @property
    def category_names(self) -> list[str]:
        """Every semantic category in the scene, sorted."""
        return sorted(set(self.categories.values()))

    def workspace(self, name: str) -> SceneWorkspace:
        """The workspace called ``name``; an unknown name fails with the known ones."""
        if name not in self.workspaces:
            raise SceneError(
                f"scene '{self.name}' has no workspace '{name}'; its workspaces: {', '.join(self.workspaces)}"
            )
        return self.workspaces[name]

    def room_of(self, xy: np.ndarray) -> str | None:
        """The name of the room containing a world xy point (None outside every room)."""
        for room in self.rooms:
            e = room.extent
            if e[0, 0] <= xy[0] <= e[0, 1] and e[1, 0] <= xy[1] <= e[1, 1]:
                return room.name
        return None

    def observed_workspace(self, base_pose: np.ndarray) -> SceneWorkspace | None:
        """The workspace the robot's view from a base pose covers most (None when it covers none enough)."""
        cover = {name: ws.view_coverage(base_pose) for name, ws in self.workspaces.items()}
        best = max(cover, key=cover.get, default=None)
        return None if best is None or cover[best] < OBSERVE_COVERAGE else self.workspaces[best]


def _quat_yaw(yaw: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


class SceneBuilder:
    """Creates static scene bodies in one PyBullet client and records their categories."""

    def __init__(self, client: int, rng: np.random.Generator) -> None:
        self.client = client
        self.rng = rng
        self.categories: dict[int, str] = {}
        self.obstacles: set[int] = set()
        self.rooms: list[Room] = []
        self.workspaces: dict[str, SceneWorkspace] = {}
        self._shape_cache: dict[tuple, tuple[int, int]] = {}

    # -- primitives ---------------------------------------------------------------------
    def box(
        self,
        category: str,
        center: tuple[float, float, float],
        half_extents: tuple[float, float, float],
        rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0),
        yaw: float = 0.0,
        obstacle: bool = True,
    ) -> int:
        """A static box body; ``obstacle`` bodies go into the base's keep-out set."""
        key = ("box", tuple(round(h, 5) for h in half_extents), tuple(round(c, 4) for c in rgba))
        if key not in self._shape_cache:
            col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half_extents, physicsClientId=self.client)
            vis = p.createVisualShape(
                p.GEOM_BOX, halfExtents=half_extents, rgbaColor=rgba, physicsClientId=self.client
            )
            self._shape_cache[key] = (col, vis)
        col, vis = self._shape_cache[key]
        body = p.createMultiBody(
            baseMass=0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=center,
            baseOrientation=_quat_yaw(yaw),
            physicsClientId=self.client,
        )
        self.categories[body] = category
        if obstacle:
            self.obstacles.add(body)
        return body

    def cylinder(
        self,
        category: str,
        center: tuple[float, float, float],
        radius: float,
        height: float,
        rgba: tuple[float, float, float, float] = (0.6, 0.6, 0.6, 1.0),
        obstacle: bool = True,
    ) -> int:
        """A static upright cylinder body."""
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=self.client)
        vis = p.createVisualShape(
            p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=rgba, physicsClientId=self.client
        )
        body = p.createMultiBody(0, col, vis, basePosition=center, physicsClientId=self.client)
        self.categories[body] = category
        if obstacle:
            self.obstacles.add(body)
        return body

    def urdf(
        self,
        category: str,
        path: str,
        position: tuple[float, float, float],
        yaw: float = 0.0,
        scale: float = 1.0,
        obstacle: bool = True,
    ) -> int:
        """A static copy of a ``pybullet_data`` model (relative ``path``), e.g. a decoration or distractor."""
        import pybullet_data

        body = p.loadURDF(
            os.path.join(pybullet_data.getDataPath(), path), position, _quat_yaw(yaw), useFixedBase=True,
            globalScaling=scale, physicsClientId=self.client,
        )
        self.categories[body] = category
        if obstacle:
            self.obstacles.add(body)
        return body

    def local_box(
        self,
        category: str,
        origin: tuple[float, float],
        yaw: float,
        local_center: tuple[float, float, float],
        half_extents: tuple[float, float, float],
        rgba: tuple[float, float, float, float],
        obstacle: bool = True,
    ) -> int:
        """A box placed in a piece of furniture's own frame (origin xy and yaw on the floor)."""
        c, s = math.cos(yaw), math.sin(yaw)
        lx, ly, lz = local_center
        center = (origin[0] + c * lx - s * ly, origin[1] + s * lx + c * ly, lz)
        return self.box(category, center, half_extents, rgba, yaw, obstacle)

    # -- rooms --------------------------------------------------------------------------
    def room(
        self,
        name: str,
        extent: tuple[tuple[float, float], tuple[float, float]],
        floor_rgba: tuple[float, float, float, float],
        doors: dict[str, list[float]] | None = None,
        walls: tuple[str, ...] = ("south", "north", "west", "east"),
    ) -> Room:
        """A room: its floor slab and walls, with doorways (``{"east": [y_centre], ...}``)."""
        (x0, x1), (y0, y1) = extent
        self.box("floor", ((x0 + x1) / 2, (y0 + y1) / 2, -0.025), ((x1 - x0) / 2, (y1 - y0) / 2, 0.025),
                 floor_rgba, obstacle=False)
        doors = doors or {}
        t, h = WALL_THICKNESS, WALL_HEIGHT
        wall_rgba = (0.92, 0.9, 0.85, 1.0)
        specs = {
            "south": ("x", y0 - t / 2, x0 - t, x1 + t),
            "north": ("x", y1 + t / 2, x0 - t, x1 + t),
            "west": ("y", x0 - t / 2, y0, y1),
            "east": ("y", x1 + t / 2, y0, y1),
        }
        for side in walls:
            axis, fixed, lo, hi = specs[side]
            cuts = sorted(doors.get(side, []))
            segments, start = [], lo
            for c in cuts:
                segments.append((start, c - DOOR_WIDTH / 2))
                start = c + DOOR_WIDTH / 2
            segments.append((start, hi))
            for a, b in segments:
                if b - a < 1e-3:
                    continue
                mid, half = (a + b) / 2, (b - a) / 2
                if axis == "x":
                    self.box("wall", (mid, fixed, h / 2), (half, t / 2, h / 2), wall_rgba)
                else:
                    self.box("wall", (fixed, mid, h / 2), (t / 2, half, h / 2), wall_rgba)
        room = Room(name, np.array(extent, dtype=np.float64))
        self.rooms.append(room)
        return room

    # -- workspaces -----------------------------------------------------------------------
    def workspace(
        self,
        name: str,
        category: str,
        room: str,
        center: tuple[float, float],
        surface_z: float,
        yaw: float,
        surface: str = "flat",
        body_ids: tuple[int, ...] = (),
        texture: str | None = None,
    ) -> SceneWorkspace:
        """Register a workspace whose 1.0 m x 0.5 m region is centred at ``center`` on ``surface_z``.

        ``yaw`` is the direction of the region's long (x) axis; the robot stands on the frame's
        -y side, facing +y.
        """
        if name in self.workspaces:
            raise SceneError(f"workspace '{name}' is defined twice")
        bounds = geometry.default_bounds((0.0, 0.0), 0.0)
        pose = np.array([center[0], center[1], surface_z, *_quat_yaw(yaw)], dtype=np.float64)
        stand = geometry.base_for_view(center, yaw)  # the calibrated view is exactly the region
        ws = SceneWorkspace(name, category, room, pose, bounds, stand, surface, tuple(body_ids), texture)
        self.workspaces[name] = ws
        return ws

    def surface_patch(
        self,
        category: str,
        center: tuple[float, float],
        size: tuple[float, float],
        top_z: float,
        yaw: float,
        style: str,
        base_rgba: tuple[float, float, float, float],
        thickness: float = 0.02,
        obstacle: bool = False,
        texture: str | None = None,
    ) -> list[int]:
        """A walkable-looking surface: flat (one slab), textured (a patchwork) or uneven (tiles
        of slightly different heights, up to 8 mm lower) — the unseen scenes' messy backgrounds.

        ``texture`` (a name of ``lovmm.sim.scenes.textures.TEXTURES``) patterns a flat slab.
        """
        if style == "flat":
            rgba = (1.0, 1.0, 1.0, 1.0) if texture else base_rgba  # the texture carries the colour
            body = self.box(category, (center[0], center[1], top_z - thickness / 2),
                            (size[0] / 2, size[1] / 2, thickness / 2), rgba, yaw, obstacle)
            if texture:
                self.apply_texture(body, texture)
            return [body]
        if texture:
            raise SceneError(f"a texture patterns flat surfaces only; '{category}' is {style}")
        n_x, n_y = max(2, round(size[0] / 0.2)), max(2, round(size[1] / 0.2))
        tx, ty = size[0] / n_x, size[1] / n_y
        c, s = math.cos(yaw), math.sin(yaw)
        ids = []
        for i in range(n_x):
            for j in range(n_y):
                lx = -size[0] / 2 + (i + 0.5) * tx
                ly = -size[1] / 2 + (j + 0.5) * ty
                shade = self.rng.uniform(-0.18, 0.18)
                if (i + j) % 2:
                    shade -= 0.1
                rgba = tuple(float(np.clip(v + shade, 0, 1)) for v in base_rgba[:3]) + (1.0,)
                dz = float(self.rng.uniform(-min(0.008, 0.6 * thickness), 0.0)) if style == "uneven" else 0.0
                h = thickness + dz
                ids.append(self.box(category, (center[0] + c * lx - s * ly, center[1] + s * lx + c * ly,
                                               top_z + dz - h / 2), (tx / 2, ty / 2, h / 2), rgba, yaw, obstacle))
        return ids

    def apply_texture(self, body: int, name: str) -> None:
        """Pattern a body's visual shape with a generated texture (``textures.TEXTURES``)."""
        from lovmm.sim.scenes.textures import texture_path

        tex = p.loadTexture(texture_path(name), physicsClientId=self.client)
        p.changeVisualShape(body, -1, textureUniqueId=tex, physicsClientId=self.client)

    def layout(self, name: str, seen: bool) -> SceneLayout:
        """The finished layout."""
        ext = np.array([[min(r.extent[0, 0] for r in self.rooms), max(r.extent[0, 1] for r in self.rooms)],
                        [min(r.extent[1, 0] for r in self.rooms), max(r.extent[1, 1] for r in self.rooms)]])
        return SceneLayout(name, self.client, list(self.rooms), dict(self.categories), dict(self.workspaces),
                           ext, set(self.obstacles), seen)


class HouseholdScene:
    """Base class of a registered household scene (one or more rooms with named workspaces).

    ``SCENES.build("bedroom-a", seed=0)`` gives the scene; ``.load(client)`` creates its bodies
    in a PyBullet client and returns the ``SceneLayout``. ``seed`` only varies the look of
    textured and uneven surfaces; furniture and workspace frames are fixed, so one map serves
    every episode of a scene.
    """

    seen: bool = True  # seen scenes have clean flat workspaces; unseen ones are messy
    rooms_description: str = ""

    def __init__(self, seed: int = 0) -> None:
        self.seed = int(seed)

    @property
    def name(self) -> str:
        """The registry name of the scene."""
        return getattr(type(self), "registry_name", type(self).__name__)

    def furnish(self, b: SceneBuilder) -> None:
        """Lay out rooms, furniture and workspaces through the builder."""
        raise NotImplementedError

    def load(self, client: int) -> SceneLayout:
        """Create the scene's static bodies in ``client`` and return its layout."""
        builder = SceneBuilder(client, np.random.default_rng(self.seed))
        self.furnish(builder)
        layout = builder.layout(self.name, self.seen)
        _check_standing_poses(layout)
        return layout


def _check_standing_poses(layout: SceneLayout) -> None:
    """Fail loudly when a scene definition puts a workspace where the robot cannot observe it."""
    for ws in layout.workspaces.values():
        if not ws.observed_from(ws.standing_pose):
            raise SceneError(f"scene '{layout.name}': the standing pose of '{ws.name}' does not observe it")
        if layout.room_of(ws.standing_pose[:2]) is None:
            raise SceneError(f"scene '{layout.name}': the standing pose of '{ws.name}' is outside every room")
