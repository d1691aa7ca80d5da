"""Procedural object generators and the named-mesh ("google objects") set.

Every generator builds its body in a ``World`` at a world ``pose`` and returns a registered
``SimObject`` carrying its language name and attributes (colour, shape, size, volume,
symmetry). Generic builders (``make_box_body``, ``make_cylinder_body``, ``make_open_container``,
``make_round_container``, ``make_prism``) are what task-specific objects (bottles, cups, food
boxes, towels, plates, baskets, bins...) are made from.

Seen and unseen attribute splits follow CLIPort: seen tasks draw from the ``SEEN`` sets in every
split; unseen tasks draw from ``UNSEEN`` sets at test time (``pick_split``).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np
import pybullet as p
import pybullet_data

from lovmm.protocol import SPLITS
from lovmm.sim import poses
from lovmm.sim.world import SimError, SimObject, World

# --- colours (CLIPort's palette and split) --------------------------------------------
COLORS: dict[str, tuple[float, float, float, float]] = {
    "blue": (0.306, 0.475, 0.655, 1.0),
    "red": (0.882, 0.341, 0.349, 1.0),
    "green": (0.349, 0.631, 0.310, 1.0),
    "orange": (0.949, 0.557, 0.169, 1.0),
    "yellow": (0.929, 0.788, 0.282, 1.0),
    "purple": (0.690, 0.478, 0.631, 1.0),
    "pink": (1.000, 0.616, 0.655, 1.0),
    "cyan": (0.463, 0.718, 0.698, 1.0),
    "brown": (0.612, 0.459, 0.373, 1.0),
    "gray": (0.729, 0.690, 0.675, 1.0),
    "white": (0.93, 0.93, 0.93, 1.0),
    "black": (0.12, 0.12, 0.13, 1.0),
}
SEEN_COLORS: tuple[str, ...] = ("blue", "red", "green", "yellow", "brown", "gray", "cyan")
UNSEEN_COLORS: tuple[str, ...] = ("blue", "red", "green", "orange", "purple", "pink", "white")
BOX_BROWN = (0.55, 0.38, 0.24, 1.0)  # the "brown box" colour, darker than brown blocks

DEFAULT_FRICTION = 0.9


def pick_split(split: str, seen: tuple[str, ...], unseen: tuple[str, ...], unseen_task: bool) -> tuple[str, ...]:
    """The attribute set a split draws from: unseen tasks use the unseen set at test time."""
    if split not in SPLITS:
        raise ValueError(f"unknown split '{split}'; choose train, val or test")
    return unseen if (unseen_task and split == "test") else seen


def rgba(color: str | tuple[float, ...]) -> list[float]:
    """RGBA of a colour name or tuple."""
    if isinstance(color, str):
        if color not in COLORS:
            raise ValueError(f"unknown colour '{color}'; known colours: {', '.join(COLORS)}")
        return list(COLORS[color])
    return list(color)


def _finish(world: World, body: int, friction: float = DEFAULT_FRICTION) -> None:
    p.changeDynamics(
        body, -1, lateralFriction=friction, spinningFriction=0.002, rollingFriction=0.0002,
        restitution=0.0, linearDamping=0.1, angularDamping=0.1, physicsClientId=world.cid,
    )


# --- generic builders ----------------------------------------------------------------
def make_box_body(
    world: World, pose: np.ndarray, size: np.ndarray, color: str | tuple, mass: float = 0.05, collide: bool = True
) -> int:
    """A solid cuboid body of full extents ``size`` centred on its origin."""
    half = (np.asarray(size, dtype=np.float64) / 2).tolist()
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=world.cid) if collide else -1
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba(color), physicsClientId=world.cid)
    body = p.createMultiBody(mass, col, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)
    _finish(world, body)
    return body


def make_cylinder_body(
    world: World, pose: np.ndarray, radius: float, height: float, color: str | tuple, mass: float = 0.05
) -> int:
    """A solid upright cylinder centred on its origin."""
    col = p.createCollisionShape(p.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=world.cid)
    vis = p.createVisualShape(p.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=rgba(color), physicsClientId=world.cid)
    body = p.createMultiBody(mass, col, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)
    _finish(world, body)
    return body


def _compound(
    world: World, pose: np.ndarray, boxes: list[tuple[np.ndarray, np.ndarray, np.ndarray]], color: str | tuple,
    mass: float, fixed: bool, cylinders: list[tuple[np.ndarray, float, float]] = (),
) -> int:
    """A rigid body made of boxes (centre, half-extents, quaternion) and upright cylinders
    (centre, radius, height), all in the body frame."""
    types = [p.GEOM_BOX] * len(boxes) + [p.GEOM_CYLINDER] * len(cylinders)
    half = [b[1].tolist() for b in boxes] + [[0, 0, 0]] * len(cylinders)
    radii = [0.0] * len(boxes) + [float(c[1]) for c in cylinders]
    lengths = [0.0] * len(boxes) + [float(c[2]) for c in cylinders]
    centres = [b[0].tolist() for b in boxes] + [np.asarray(c[0]).tolist() for c in cylinders]
    orns = [b[2].tolist() for b in boxes] + [poses.IDENTITY_QUAT.tolist()] * len(cylinders)
    col = p.createCollisionShapeArray(types, radii=radii, halfExtents=half, lengths=lengths,
                                      collisionFramePositions=centres, collisionFrameOrientations=orns,
                                      physicsClientId=world.cid)
    vis = p.createVisualShapeArray(types, radii=radii, halfExtents=half, lengths=lengths,
                                   visualFramePositions=centres, visualFrameOrientations=orns,
                                   rgbaColors=[rgba(color)] * len(types), physicsClientId=world.cid)
    body = p.createMultiBody(0.0 if fixed else mass, col, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)
    _finish(world, body)
    return body


def make_open_container(
    world: World, pose: np.ndarray, inner: np.ndarray, wall: float = 0.01, color: str | tuple = BOX_BROWN,
    mass: float = 0.5, fixed: bool = False,
) -> int:
    """An open-top box: a floor and four walls around an interior of full extents ``inner`` (x, y, z).

    The body origin is at the centre of the floor's top face (the interior bottom).
    """
    ix, iy, iz = (float(v) for v in inner)
    q = poses.IDENTITY_QUAT
    boxes = [
        (np.array([0, 0, -wall / 2]), np.array([ix / 2 + wall, iy / 2 + wall, wall / 2]), q),
        (np.array([ix / 2 + wall / 2, 0, iz / 2]), np.array([wall / 2, iy / 2 + wall, iz / 2]), q),
        (np.array([-ix / 2 - wall / 2, 0, iz / 2]), np.array([wall / 2, iy / 2 + wall, iz / 2]), q),
        (np.array([0, iy / 2 + wall / 2, iz / 2]), np.array([ix / 2, wall / 2, iz / 2]), q),
        (np.array([0, -iy / 2 - wall / 2, iz / 2]), np.array([ix / 2, wall / 2, iz / 2]), q),
    ]
    return _compound(world, pose, boxes, color, mass, fixed)


def make_round_container(
    world: World, pose: np.ndarray, radius: float, height: float, wall: float = 0.006, color: str | tuple = "gray",
    segments: int = 14, floor: float = 0.006, mass: float = 0.2, fixed: bool = False,
) -> int:
    """A bowl/cup/bin: a round floor of ``radius`` and a ring of ``segments`` wall slabs of ``height``.

    The body origin is at the centre of the floor's top face. The wall slabs stand on the floor
    disc (which reaches under them), so only the disc touches the surface the container rests on:
    slabs reaching down to the surface too gave the same outline and the same top-down image but
    four contact points each, 60 per bowl, and most of a settle's time (2026-12-24).
    """
    boxes: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
    side = 2 * (radius + wall) * math.tan(math.pi / segments) + 0.002
    for i in range(segments):
        a = 2 * math.pi * i / segments
        c = np.array([(radius + wall / 2) * math.cos(a), (radius + wall / 2) * math.sin(a), height / 2])
        boxes.append((c, np.array([wall / 2, side / 2, height / 2]), poses.yaw_quat(a)))
    floor_disc = [(np.array([0.0, 0.0, -floor / 2]), radius + wall, floor)]
    return _compound(world, pose, boxes, color, mass, fixed, cylinders=floor_disc)


def polygon(shape: str, size: float) -> list[np.ndarray]:
    """The 2-D outline of a named kit/packing shape as a list of convex polygons (vertices (k, 2))."""
    r = size / 2

    def reg(n: int, rad: float, phase: float = 0.0) -> np.ndarray:
        return np.array([[rad * math.cos(phase + 2 * math.pi * i / n), rad * math.sin(phase + 2 * math.pi * i / n)] for i in range(n)])

    if shape == "square":
        return [reg(4, r * math.sqrt(2) * 0.8, math.pi / 4)]
    if shape == "triangle":
        return [reg(3, r, math.pi / 2)]
    if shape == "pentagon":
        return [reg(5, r, math.pi / 2)]
    if shape == "hexagon":
        return [reg(6, r)]
    if shape == "circle":
        return [reg(20, r * 0.9)]
    if shape == "diamond":
        return [np.array([[r, 0], [0, r * 0.6], [-r, 0], [0, -r * 0.6]])]
    if shape == "rectangle":
        return [np.array([[r, r * 0.5], [-r, r * 0.5], [-r, -r * 0.5], [r, -r * 0.5]])]
    if shape == "trapezoid":
        return [np.array([[r * 0.8, -r * 0.4], [r * 0.8, r * 0.4], [-r * 0.8, r * 0.8], [-r * 0.8, -r * 0.8]])]
    if shape == "cross":
        w = r * 0.35
        return [np.array([[r, w], [-r, w], [-r, -w], [r, -w]]), np.array([[w, r], [-w, r], [-w, -r], [w, -r]])]
    if shape == "star":
        outer, inner = reg(5, r, math.pi / 2), reg(5, r * 0.42, math.pi / 2 + math.pi / 5)
        parts = [inner]
        for i in range(5):
            parts.append(np.array([outer[i], inner[(i - 1) % 5], inner[i]]))
        return parts
    if shape == "letter L":
        t = r * 0.4
        return [np.array([[r, -r], [r, -r + t], [-r, -r + t], [-r, -r]]), np.array([[r, -r + t], [r, r * 0.3], [r - t, r * 0.3], [r - t, -r + t]])]
    if shape == "letter T":
        t = r * 0.4
        return [np.array([[r, -r], [r, r], [r - t, r], [r - t, -r]]), np.array([[r - t, -t / 2], [r - t, t / 2], [-r, t / 2], [-r, -t / 2]])]
    raise ValueError(f"unknown shape '{shape}'; known shapes: {', '.join(SHAPE_SYMMETRY)}")


# rotational symmetry about z of each shape (0 = any yaw; 2 pi = none)
SHAPE_SYMMETRY: dict[str, float] = {
    "square": math.pi / 2, "triangle": 2 * math.pi / 3, "pentagon": 2 * math.pi / 5, "hexagon": math.pi / 3,
    "circle": 0.0, "diamond": math.pi, "rectangle": math.pi, "trapezoid": 2 * math.pi, "cross": math.pi / 2,
    "star": 2 * math.pi / 5, "letter L": 2 * math.pi, "letter T": 2 * math.pi,
}
SEEN_SHAPES: tuple[str, ...] = ("square", "triangle", "pentagon", "hexagon", "circle", "star", "cross", "diamond")
UNSEEN_SHAPES: tuple[str, ...] = ("rectangle", "trapezoid", "letter L", "letter T")


def _prism_mesh(parts: list[np.ndarray], thickness: float) -> tuple[list[list[float]], list[int]]:
    """Triangle mesh (vertices, indices) of the union of convex prisms (overlaps are harmless visually)."""
    verts: list[list[float]] = []
    idx: list[int] = []
    for poly in parts:
        k, base = len(poly), len(verts)
        for z in (-thickness / 2, thickness / 2):
            verts += [[float(x), float(y), z] for x, y in poly]
        for i in range(1, k - 1):
            idx += [base, base + i + 1, base + i]  # bottom (facing down)
            idx += [base + k, base + k + i, base + k + i + 1]  # top
        for i in range(k):
            j = (i + 1) % k
            idx += [base + i, base + j, base + k + j, base + i, base + k + j, base + k + i]
    return verts, idx


def make_prism(
    world: World, pose: np.ndarray, shape: str, size: float, thickness: float, color: str | tuple,
    mass: float = 0.03, collide: bool = True,
) -> int:
    """A flat prism of a named shape (``polygon``), centred on its origin; collision is its convex hull."""
    parts = polygon(shape, size)
    verts, idx = _prism_mesh(parts, thickness)
    vis = p.createVisualShape(p.GEOM_MESH, vertices=verts, indices=idx, rgbaColor=rgba(color), physicsClientId=world.cid)
    col = -1
    if collide:
        hull = np.concatenate(parts)
        hv = [[float(x), float(y), z] for z in (-thickness / 2, thickness / 2) for x, y in hull]
        col = p.createCollisionShape(p.GEOM_MESH, vertices=hv, physicsClientId=world.cid)
    body = p.createMultiBody(mass if collide else 0.0, col, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)
    _finish(world, body)
    return body


def polygon_area(parts: list[np.ndarray]) -> float:
    """Area of a shape's outline (sum of its convex parts, overlaps counted once approximately)."""
    total = 0.0
    for poly in parts:
        x, y = poly[:, 0], poly[:, 1]
        total += 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))
    return total


# --- task objects --------------------------------------------------------------------
def block(world: World, pose: np.ndarray, size: np.ndarray, color: str, name: str | None = None) -> SimObject:
    """A coloured cuboid block (pose = its centre)."""
    size = np.asarray(size, dtype=np.float64)
    body = make_box_body(world, pose, size, color, mass=0.05)
    sym = math.pi / 2 if abs(size[0] - size[1]) < 1e-6 else math.pi
    return world.add(SimObject(body, name or f"{color} block", "block", color=color, size=size,
                               volume=float(np.prod(size)), symmetry=sym, bottom=float(size[2] / 2)))


def brown_box(world: World, pose: np.ndarray, inner: np.ndarray, fixed: bool = False, wall: float = 0.01) -> SimObject:
    """The brown container box (pose = centre of its interior floor)."""
    inner = np.asarray(inner, dtype=np.float64)
    body = make_open_container(world, pose, inner, wall=wall, color=BOX_BROWN, mass=1.0, fixed=fixed)
    return world.add(SimObject(body, "brown box", "box", color="brown", size=inner + [2 * wall, 2 * wall, wall],
                               graspable=False, fixed=fixed, bottom=wall, inner=np.array([inner[0] / 2, inner[1] / 2, inner[2]])))


def bowl(world: World, pose: np.ndarray, color: str, radius: float = 0.055, height: float = 0.035, fixed: bool = False) -> SimObject:
    """A coloured bowl (pose = centre of its floor top)."""
    body = make_round_container(world, pose, radius, height, color=color, fixed=fixed, mass=0.3)
    return world.add(SimObject(body, f"{color} bowl", "bowl", color=color, size=np.array([2 * radius, 2 * radius, height]),
                               symmetry=0.0, graspable=False, fixed=fixed, bottom=0.006, inner=np.array([radius, radius, height])))


def shape_object(world: World, pose: np.ndarray, shape: str, color: str, size: float = 0.08, thickness: float = 0.02) -> SimObject:
    """A flat shaped piece for kits and shape packing (pose = its centre)."""
    body = make_prism(world, pose, shape, size, thickness, color)
    area = polygon_area(polygon(shape, size))
    return world.add(SimObject(body, f"{color} {shape}", "shape", color=color, shape=shape,
                               size=np.array([size, size, thickness]), volume=area * thickness,
                               symmetry=SHAPE_SYMMETRY[shape], bottom=thickness / 2))


def kit_board(world: World, pose: np.ndarray, size: np.ndarray, holes: list[tuple[str, np.ndarray, float]],
              hole_size: float = 0.08) -> tuple[SimObject, list[SimObject]]:
    """A brown board (pose = centre of its top face) with dark hole silhouettes of the given shapes.

    ``holes`` are (shape, (x, y) on the board, yaw). The silhouettes are visual only, recessed
    into the top face so their colour shows in the heightmap where the pieces go.
    """
    size = np.asarray(size, dtype=np.float64)
    body = make_box_body(world, poses.multiply(pose, poses.make_pose([0, 0, -size[2] / 2])), size, BOX_BROWN, mass=0.0)
    board = world.add(SimObject(body, "kit board", "kit", color="brown", size=size, graspable=False, fixed=True,
                                bottom=size[2]))
    hole_objs = []
    for shape, xy, yaw in holes:
        local = poses.make_pose([xy[0], xy[1], -0.0005], poses.yaw_quat(yaw))
        hb = make_prism(world, poses.multiply(pose, local), shape, hole_size * 1.08, 0.002, (0.2, 0.15, 0.1, 1.0), collide=False)
        hole_objs.append(world.add(SimObject(hb, f"{shape} hole", "hole", shape=shape, graspable=False, fixed=True,
                                             symmetry=SHAPE_SYMMETRY[shape])))
    return board, hole_objs


# --- named meshes: the open-vocabulary object set --------------------------------------
@dataclass(frozen=True)
class MeshSpec:
    """A named mesh from pybullet_data: files, upright orientation, target size and colour."""

    name: str
    visual: str
    collision: str
    rest_rpy: tuple[float, float, float]
    size: float  # largest extent after scaling (m)
    color: tuple[float, float, float, float] | None = None


GOOGLE_OBJECTS: dict[str, MeshSpec] = {
    s.name: s
    for s in (
        MeshSpec("rubber duck", "duck.obj", "duck_vhacd.obj", (math.pi / 2, 0, 0), 0.08, (0.95, 0.85, 0.2, 1)),
        MeshSpec("teddy bear", "teddy2_VHACD_CHs.obj", "teddy2_VHACD_CHs.obj", (math.pi / 2, 0, 0), 0.08, (0.6, 0.42, 0.25, 1)),
        MeshSpec("mug", "objects/mug.obj", "objects/mug_col.obj", (0, 0, 0), 0.08, (0.85, 0.85, 0.9, 1)),
        MeshSpec("lego brick", "lego/lego.obj", "lego/lego.obj", (0, 0, 0), 0.06, (0.9, 0.2, 0.2, 1)),
        MeshSpec("jenga block", "jenga/jenga.obj", "jenga/jenga.obj", (0, 0, 0), 0.05, (0.85, 0.7, 0.5, 1)),
        MeshSpec("stanford bunny", "bunny.obj", "bunny.obj", (math.pi / 2, 0, 0), 0.08, (0.8, 0.75, 0.7, 1)),
        MeshSpec("toy cylinder", "toys/cylinder.obj", "toys/cylinder.obj", (0, 0, 0), 0.07, (0.3, 0.5, 0.9, 1)),
        MeshSpec("toy prism", "toys/prism.obj", "toys/prism.obj", (0, 0, 0), 0.07, (0.3, 0.8, 0.4, 1)),
        MeshSpec("donut", "torus/torus_textured.obj", "torus/torus_textured.obj", (math.pi / 2, 0, 0), 0.08, (0.85, 0.55, 0.35, 1)),
        MeshSpec("stone", "stone.obj", "stone.obj", (0, 0, 0), 0.07, (0.5, 0.5, 0.52, 1)),
        MeshSpec("toy cube", "toys/cube.obj", "toys/cube.obj", (0, 0, 0), 0.06, (0.9, 0.6, 0.2, 1)),
        MeshSpec("shape sorter", "toys/shape_sorter.obj", "toys/shape_sorter.obj", (0, 0, 0), 0.07, (0.2, 0.6, 0.8, 1)),
    )
}
SEEN_GOOGLE_OBJECTS: tuple[str, ...] = (
    "rubber duck", "teddy bear", "mug", "lego brick", "jenga block", "stanford bunny", "toy cylinder", "toy prism",
)
UNSEEN_GOOGLE_OBJECTS: tuple[str, ...] = ("donut", "stone", "toy cube", "shape sorter")

_MESH_FRAMES: dict[tuple[str, tuple[float, float, float]], tuple[np.ndarray, np.ndarray]] = {}


def _mesh_path(rel: str) -> str:
    path = os.path.join(pybullet_data.getDataPath(), rel)
    if not os.path.isfile(path):
        raise SimError(f"mesh {rel} is missing from pybullet_data ({path}); reinstall pybullet")
    return path


def _mesh_unit_aabb(world: World, spec: MeshSpec) -> tuple[np.ndarray, np.ndarray]:
    """AABB (lo, hi) of the collision mesh at unit scale in its rest orientation (cached per process)."""
    key = (spec.collision, spec.rest_rpy)
    if key not in _MESH_FRAMES:
        q = p.getQuaternionFromEuler(spec.rest_rpy)
        col = p.createCollisionShape(p.GEOM_MESH, fileName=_mesh_path(spec.collision), collisionFrameOrientation=q,
                                     physicsClientId=world.cid)
        tmp = p.createMultiBody(0, col, physicsClientId=world.cid)
        lo, hi = p.getAABB(tmp, physicsClientId=world.cid)
        p.removeBody(tmp, physicsClientId=world.cid)
        _MESH_FRAMES[key] = (np.array(lo), np.array(hi))
    return _MESH_FRAMES[key]


def google_object(world: World, pose: np.ndarray, name: str, scale: float = 1.0) -> SimObject:
    """A named mesh object, re-centred so its origin is its bounding-box centre (pose = that centre)."""
    if name not in GOOGLE_OBJECTS:
        raise ValueError(f"unknown object '{name}'; known objects: {', '.join(GOOGLE_OBJECTS)}")
    spec = GOOGLE_OBJECTS[name]
    lo, hi = _mesh_unit_aabb(world, spec)
    s = spec.size * scale / float(np.max(hi - lo))
    centre = (lo + hi) / 2 * s
    q = p.getQuaternionFromEuler(spec.rest_rpy)
    col = p.createCollisionShape(p.GEOM_MESH, fileName=_mesh_path(spec.collision), meshScale=[s] * 3,
                                 collisionFramePosition=(-centre).tolist(), collisionFrameOrientation=q, physicsClientId=world.cid)
    vis = p.createVisualShape(p.GEOM_MESH, fileName=_mesh_path(spec.visual), meshScale=[s] * 3,
                              visualFramePosition=(-centre).tolist(), visualFrameOrientation=q,
                              rgbaColor=list(spec.color) if spec.color else None, physicsClientId=world.cid)
    body = p.createMultiBody(0.05, col, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)
    _finish(world, body)
    ext = (hi - lo) * s
    # Volume proxy: the bounding box, scaled by a typical fill of 0.5 (the TSR uses ratios only).
    return world.add(SimObject(body, name, "google", size=ext, volume=float(np.prod(ext)) * 0.5, bottom=float(ext[2] / 2)))
