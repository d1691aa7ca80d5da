"""Procedural objects of the unseen tasks (Task-I to Task-P).

Every generator takes a ``World``, a ``numpy.random.Generator`` (where it randomises) and a world
pose, builds one rigid body from compound primitive shapes (no mesh files, so cheap to simulate
and render) and returns the registered ``SimObject``: its language name, kind, colour, solid
volume (for the volume-based TSR) and, for containers, the interior the oracle fills.
``attrs["category"]`` is the group word the language uses ("supplement bottles", "boots").

Frames follow ``lovmm.sim.objects``: an object's origin is its bounding-box centre (``bottom`` =
half its height); a container's origin is the centre of its floor's top face, with ``inner`` =
(half x, half y, wall height) of the interior. None of these objects is used by the seen tasks:
they stand in for the Google Scanned Objects of the paper's unseen set.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pybullet as p

from lovmm import geometry
from lovmm.sim import poses
from lovmm.sim.objects import COLORS
from lovmm.sim.world import SimObject, World

MAX_VISUAL_PARTS = 16
BROWN_WOOD = (0.55, 0.36, 0.20, 1.0)
BLACK = (0.08, 0.08, 0.09, 1.0)
GREY = (0.52, 0.53, 0.55, 1.0)
SOIL = (0.30, 0.20, 0.12, 1.0)


def color_rgba(name: str) -> tuple[float, float, float, float]:
    """RGBA of a palette colour name (``lovmm.sim.objects.COLORS``)."""
    if name not in COLORS:
        raise ValueError(f"unknown colour '{name}'; known colours: {', '.join(COLORS)}")
    return tuple(COLORS[name])  # type: ignore[return-value]


@dataclass
class Part:
    """One primitive of a compound body, in the body frame."""

    geom: int  # p.GEOM_BOX | p.GEOM_CYLINDER | p.GEOM_SPHERE
    size: tuple[float, ...]  # box: half extents (3); cylinder: (radius, length); sphere: (radius,)
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rgba: tuple[float, float, float, float] = (0.5, 0.5, 0.5, 1.0)
    orn: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    collide: bool = True

    def volume(self) -> float:
        """Solid volume of the primitive in cubic metres."""
        if self.geom == p.GEOM_BOX:
            return 8.0 * self.size[0] * self.size[1] * self.size[2]
        if self.geom == p.GEOM_CYLINDER:
            return math.pi * self.size[0] ** 2 * self.size[1]
        return 4.0 / 3.0 * math.pi * self.size[0] ** 3


def build_compound(
    world: World, parts: list[Part], pose: np.ndarray, mass: float, friction: float = 0.9
) -> int:
    """Create one rigid body from primitive parts at a world ``pose`` (7,); mass 0 = fixed."""
    if len(parts) > MAX_VISUAL_PARTS:
        # PyBullet's createVisualShapeArray crashes the process beyond 16 shapes.
        raise ValueError(f"a compound body takes at most {MAX_VISUAL_PARTS} parts; got {len(parts)}")
    cols = [pt for pt in parts if pt.collide]

    def shape_kwargs(ps: list[Part]) -> dict[str, Any]:
        return {
            "shapeTypes": [pt.geom for pt in ps],
            "halfExtents": [list(pt.size) if pt.geom == p.GEOM_BOX else [0, 0, 0] for pt in ps],
            "radii": [pt.size[0] if pt.geom != p.GEOM_BOX else 0.0 for pt in ps],
            "lengths": [pt.size[1] if pt.geom == p.GEOM_CYLINDER else 0.0 for pt in ps],
        }

    cid = world.cid
    col_id = p.createCollisionShapeArray(
        **shape_kwargs(cols),
        collisionFramePositions=[list(pt.pos) for pt in cols],
        collisionFrameOrientations=[list(pt.orn) for pt in cols],
        physicsClientId=cid,
    )
    vis_id = p.createVisualShapeArray(
        **shape_kwargs(parts),
        visualFramePositions=[list(pt.pos) for pt in parts],
        visualFrameOrientations=[list(pt.orn) for pt in parts],
        rgbaColors=[list(pt.rgba) for pt in parts],
        physicsClientId=cid,
    )
    body = p.createMultiBody(
        baseMass=mass,
        baseCollisionShapeIndex=col_id,
        baseVisualShapeIndex=vis_id,
        basePosition=[float(v) for v in pose[:3]],
        baseOrientation=[float(v) for v in pose[3:7]],
        physicsClientId=cid,
    )
    p.changeDynamics(
        body,
        -1,
        lateralFriction=friction,
        spinningFriction=0.002,
        rollingFriction=0.0002,
        restitution=0.0,
        linearDamping=0.1,
        angularDamping=0.1,
        physicsClientId=cid,
    )
    return body


def _shade(rgba: tuple[float, ...], factor: float) -> tuple[float, float, float, float]:
    """A darker (factor < 1) or lighter (factor > 1) version of a colour."""
    return tuple(float(np.clip(c * factor, 0.0, 1.0)) for c in rgba[:3]) + (1.0,)  # type: ignore[return-value]


def _solid_volume(parts: list[Part]) -> float:
    return float(sum(pt.volume() for pt in parts if pt.collide))


def _mass(volume: float, density: float) -> float:
    # Light objects keep the suction primitive reliable; the floor keeps tiny parts from floating.
    return max(0.02, volume * density)


def _graspable(
    world: World,
    body: int,
    name: str,
    kind: str,
    color: str | None,
    half: np.ndarray,
    volume: float,
    symmetry: float,
    **attrs: Any,
) -> SimObject:
    return world.add(
        SimObject(
            body,
            name,
            kind,
            color=color,
            size=2 * np.asarray(half, dtype=np.float64),
            volume=float(volume),
            symmetry=symmetry,
            bottom=float(half[2]),
            attrs=dict(attrs),
        )
    )


# --------------------------------------------------------------------------------------------
# Supplement bottles (Task-I)
# --------------------------------------------------------------------------------------------

SUPPLEMENT_BOTTLE_KINDS: dict[str, dict[str, Any]] = {
    # kind: radius range, body height range, cap radius factor
    "vitamin bottle": {"radius": (0.024, 0.028), "height": (0.060, 0.072), "cap": 0.9},
    "fish oil bottle": {"radius": (0.026, 0.030), "height": (0.072, 0.085), "cap": 0.8},
    "protein jar": {"radius": (0.032, 0.036), "height": (0.065, 0.078), "cap": 1.0},
    "pill bottle": {"radius": (0.020, 0.023), "height": (0.050, 0.062), "cap": 1.05},
    "probiotic bottle": {"radius": (0.022, 0.025), "height": (0.065, 0.078), "cap": 0.8},
}
BOTTLE_COLORS = ("white", "orange", "yellow", "cyan", "purple", "green", "brown")


def supplement_bottle(
    world: World, rng: np.random.Generator, pose: np.ndarray, kind: str | None = None
) -> SimObject:
    """An upright supplement bottle: body cylinder, label band and a cap of another colour."""
    kind = kind or str(rng.choice(sorted(SUPPLEMENT_BOTTLE_KINDS)))
    if kind not in SUPPLEMENT_BOTTLE_KINDS:
        raise ValueError(
            f"unknown bottle kind {kind!r}; expected one of {', '.join(SUPPLEMENT_BOTTLE_KINDS)}"
        )
    spec = SUPPLEMENT_BOTTLE_KINDS[kind]
    r = float(rng.uniform(*spec["radius"]))
    h = float(rng.uniform(*spec["height"]))
    cap_r, cap_h = r * spec["cap"], 0.016
    color = str(rng.choice(BOTTLE_COLORS))
    cap_color = str(rng.choice([c for c in ("white", "blue", "red", "green", "orange") if c != color]))
    total = h + cap_h
    z_body = -total / 2 + h / 2
    parts = [
        Part(p.GEOM_CYLINDER, (r, h), (0, 0, z_body), color_rgba(color)),
        Part(p.GEOM_CYLINDER, (cap_r, cap_h), (0, 0, total / 2 - cap_h / 2), color_rgba(cap_color)),
        # The label is a slightly wider visual band, so the bottle reads as a product.
        Part(
            p.GEOM_CYLINDER,
            (r * 1.03, h * 0.45),
            (0, 0, z_body),
            _shade(color_rgba(cap_color), 0.8),
            collide=False,
        ),
    ]
    vol = _solid_volume(parts)
    hx = max(r, cap_r)
    body = build_compound(world, parts, pose, _mass(vol, 500.0))
    return _graspable(
        world,
        body,
        f"{color} {kind}",
        "bottle",
        color,
        np.array([hx, hx, total / 2]),
        vol,
        0.0,
        category="supplement bottles",
        subkind=kind,
        radius=max(r, cap_r),
    )


# --------------------------------------------------------------------------------------------
# Shoes (Task-J)
# --------------------------------------------------------------------------------------------

SHOE_KINDS = ("boots", "sneakers", "slippers", "sandals", "high heels")
SHOE_SINGULAR = {
    "boots": "boot",
    "sneakers": "sneaker",
    "slippers": "slipper",
    "sandals": "sandal",
    "high heels": "high heel",
}
SHOE_COLORS = ("red", "blue", "white", "orange", "purple", "pink", "brown", "black")


def shoe(world: World, rng: np.random.Generator, pose: np.ndarray, kind: str | None = None) -> SimObject:
    """A shoe of one of ``SHOE_KINDS`` standing on its sole, toe towards +x of its frame."""
    kind = kind or str(rng.choice(SHOE_KINDS))
    length = float(rng.uniform(0.16, 0.19))
    width = float(rng.uniform(0.06, 0.072))
    color = str(rng.choice(SHOE_COLORS))
    main = color_rgba(color)
    sole_rgba = _shade(main, 0.45) if color != "black" else color_rgba("gray")
    hl, hw = length / 2, width / 2
    if kind == "boots":
        sole_h, shaft_h = 0.02, float(rng.uniform(0.085, 0.10))
        top = sole_h + shaft_h
        parts = [
            Part(p.GEOM_BOX, (hl, hw, sole_h / 2), (0, 0, -top / 2 + sole_h / 2), sole_rgba),
            Part(
                p.GEOM_BOX,
                (hl * 0.45, hw * 0.95, shaft_h / 2),
                (-hl * 0.5, 0, -top / 2 + sole_h + shaft_h / 2),
                main,
            ),
            Part(p.GEOM_BOX, (hl * 0.55, hw * 0.9, 0.02), (hl * 0.42, 0, -top / 2 + sole_h + 0.02), main),
        ]
    elif kind == "sneakers":
        sole_h, up_h = 0.02, float(rng.uniform(0.04, 0.05))
        top = sole_h + up_h
        parts = [
            Part(p.GEOM_BOX, (hl, hw, sole_h / 2), (0, 0, -top / 2 + sole_h / 2), color_rgba("white")),
            Part(
                p.GEOM_BOX,
                (hl * 0.92, hw * 0.9, up_h / 2),
                (-hl * 0.05, 0, -top / 2 + sole_h + up_h / 2),
                main,
            ),
            Part(
                p.GEOM_BOX,
                (hl * 0.35, hw * 0.3, 0.0015),
                (hl * 0.2, 0, top / 2 + 0.0015),
                color_rgba("white"),
                collide=False,
            ),
        ]
    elif kind == "slippers":
        sole_h = 0.018
        top = sole_h + 0.022
        parts = [
            Part(p.GEOM_BOX, (hl, hw, sole_h / 2), (0, 0, -top / 2 + sole_h / 2), main),
            Part(
                p.GEOM_BOX, (hl * 0.35, hw * 0.95, 0.011), (hl * 0.45, 0, top / 2 - 0.011), _shade(main, 1.3)
            ),
        ]
    elif kind == "sandals":
        sole_h = 0.015
        top = sole_h + 0.02
        strap = _shade(main, 0.7)
        parts = [
            Part(p.GEOM_BOX, (hl, hw, sole_h / 2), (0, 0, -top / 2 + sole_h / 2), sole_rgba),
            Part(p.GEOM_BOX, (0.012, hw, 0.01), (hl * 0.45, 0, top / 2 - 0.01), strap),
            Part(p.GEOM_BOX, (0.012, hw, 0.01), (-hl * 0.15, 0, top / 2 - 0.01), strap),
        ]
    elif kind == "high heels":
        heel_h = float(rng.uniform(0.045, 0.055))
        top = heel_h + 0.012
        parts = [
            # A flat plate (the insole) resting on a toe block and a thin heel.
            Part(p.GEOM_BOX, (hl, hw * 0.85, 0.006), (0, 0, top / 2 - 0.006), main),
            Part(
                p.GEOM_BOX, (hl * 0.4, hw * 0.85, (top - 0.012) / 2), (hl * 0.6, 0, -0.006), _shade(main, 0.8)
            ),
            Part(p.GEOM_BOX, (0.012, 0.012, (top - 0.012) / 2), (-hl + 0.015, 0, -0.006), sole_rgba),
        ]
    else:
        raise ValueError(f"unknown shoe kind {kind!r}; expected one of {', '.join(SHOE_KINDS)}")
    vol = _solid_volume(parts)
    body = build_compound(world, parts, pose, _mass(vol, 250.0))
    return _graspable(
        world,
        body,
        f"{color} {SHOE_SINGULAR[kind]}",
        "shoe",
        color,
        np.array([hl, hw, top / 2]),
        vol,
        2 * math.pi,
        category=kind,
        subkind=kind,
    )


# --------------------------------------------------------------------------------------------
# Food boxes (Task-K)
# --------------------------------------------------------------------------------------------

FOOD_BOX_KINDS: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    # kind: ranges of full length, width, height (lying flat)
    "cereal box": ((0.14, 0.16), (0.09, 0.10), (0.040, 0.050)),
    "cracker box": ((0.12, 0.14), (0.08, 0.09), (0.040, 0.045)),
    "tea box": ((0.10, 0.12), (0.065, 0.075), (0.045, 0.055)),
    "cookie box": ((0.12, 0.14), (0.085, 0.095), (0.035, 0.040)),
    "pasta box": ((0.14, 0.16), (0.07, 0.08), (0.035, 0.040)),
}
FOOD_BOX_COLORS = ("red", "yellow", "orange", "green", "blue", "purple")


def food_box(world: World, rng: np.random.Generator, pose: np.ndarray, kind: str | None = None) -> SimObject:
    """A printed cardboard food box lying flat, with a label panel on its top face."""
    kind = kind or str(rng.choice(sorted(FOOD_BOX_KINDS)))
    if kind not in FOOD_BOX_KINDS:
        raise ValueError(f"unknown food box kind {kind!r}; expected one of {', '.join(FOOD_BOX_KINDS)}")
    (l0, l1), (w0, w1), (h0, h1) = FOOD_BOX_KINDS[kind]
    hl, hw, hh = rng.uniform(l0, l1) / 2, rng.uniform(w0, w1) / 2, rng.uniform(h0, h1) / 2
    color = str(rng.choice(FOOD_BOX_COLORS))
    label = str(rng.choice([c for c in ("white", "yellow", "red", "blue") if c != color]))
    parts = [
        Part(p.GEOM_BOX, (hl, hw, hh), (0, 0, 0), color_rgba(color)),
        Part(
            p.GEOM_BOX,
            (hl * 0.55, hw * 0.6, 0.001),
            (hl * 0.15, 0, hh + 0.001),
            color_rgba(label),
            collide=False,
        ),
    ]
    vol = _solid_volume(parts)
    body = build_compound(world, parts, pose, _mass(vol, 150.0))
    return _graspable(
        world,
        body,
        f"{color} {kind}",
        "food box",
        color,
        np.array([hl, hw, hh]),
        vol,
        math.pi,
        category="food boxes",
        subkind=kind,
    )


# --------------------------------------------------------------------------------------------
# Stackable plant cups (Task-L)
# --------------------------------------------------------------------------------------------

CUP_RADIUS = 0.034
CUP_HEIGHT = 0.05


def plant_cup(world: World, pose: np.ndarray, color: str) -> SimObject:
    """A plant container cup with a rim and a soil top; equal cups stack base on rim."""
    r, h, rim_h = CUP_RADIUS, CUP_HEIGHT, 0.008
    main = color_rgba(color)
    parts = [
        Part(p.GEOM_CYLINDER, (r * 0.88, h - rim_h), (0, 0, -rim_h / 2), main),
        Part(p.GEOM_CYLINDER, (r, rim_h), (0, 0, h / 2 - rim_h / 2), _shade(main, 0.8)),
        Part(p.GEOM_CYLINDER, (r * 0.45, 0.0015), (0, 0, h / 2 + 0.00075), SOIL, collide=False),
    ]
    vol = _solid_volume(parts)
    body = build_compound(world, parts, pose, 0.06, friction=1.0)
    return _graspable(
        world, body, f"{color} cup", "cup", color, np.array([r, r, h / 2]), vol, 0.0, category="cups"
    )


# --------------------------------------------------------------------------------------------
# Toys (Task-M, Task-O)
# --------------------------------------------------------------------------------------------

TOY_KINDS = ("toy car", "toy robot", "toy airplane", "toy train", "toy dinosaur", "toy rocket")
TOY_COLORS = ("red", "blue", "yellow", "green", "orange", "purple")


def _recentre(parts: list[Part]) -> tuple[list[Part], np.ndarray]:
    """Shift parts so the frame is the centre of their (collision) bounding box; returns half extents."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for pt in parts:
        if not pt.collide:
            continue
        rot = np.array(p.getMatrixFromQuaternion(pt.orn)).reshape(3, 3)
        if pt.geom == p.GEOM_BOX:
            local = np.array(pt.size)
        elif pt.geom == p.GEOM_CYLINDER:
            local = np.array([pt.size[0], pt.size[0], pt.size[1] / 2])
        else:
            local = np.array([pt.size[0]] * 3)
        ext = np.abs(rot) @ local
        lo = np.minimum(lo, np.array(pt.pos) - ext)
        hi = np.maximum(hi, np.array(pt.pos) + ext)
    c = (lo + hi) / 2
    moved = [Part(pt.geom, pt.size, tuple(np.array(pt.pos) - c), pt.rgba, pt.orn, pt.collide) for pt in parts]  # type: ignore[arg-type]
    return moved, (hi - lo) / 2


def toy(world: World, rng: np.random.Generator, pose: np.ndarray, kind: str | None = None) -> SimObject:
    """A small toy of one of ``TOY_KINDS`` made of a few primitives, lying stably."""
    kind = kind or str(rng.choice(TOY_KINDS))
    color = str(rng.choice(TOY_COLORS))
    c1 = color_rgba(color)
    c2 = color_rgba(str(rng.choice([c for c in TOY_COLORS if c != color])))
    dark = BLACK
    s = float(rng.uniform(0.9, 1.1))
    q_roll90 = tuple(p.getQuaternionFromEuler([math.pi / 2, 0, 0]))
    q_pitch90 = tuple(p.getQuaternionFromEuler([0, math.pi / 2, 0]))
    if kind == "toy car":
        hl, hw, hh, wr = 0.05 * s, 0.028 * s, 0.016 * s, 0.013 * s
        parts = [
            Part(p.GEOM_BOX, (hl, hw, hh), (0, 0, wr + hh - 0.004), c1),
            Part(
                p.GEOM_BOX,
                (hl * 0.55, hw * 0.9, 0.0075 * s),
                (-hl * 0.1, 0, wr + 2 * hh - 0.004 + 0.0075 * s),
                c2,
            ),
        ] + [
            Part(p.GEOM_CYLINDER, (wr, 0.01), (sx * hl * 0.65, sy * hw, wr), dark, q_roll90)  # type: ignore[arg-type]
            for sx in (-1, 1)
            for sy in (-1, 1)
        ]
    elif kind == "toy robot":
        bh, head = 0.045 * s, 0.02 * s
        parts = [
            Part(p.GEOM_BOX, (0.028 * s, 0.02 * s, bh / 2), (0, 0, bh / 2), c1),
            Part(p.GEOM_BOX, (0.017 * s, 0.017 * s, head / 2), (0, 0, bh + head / 2), c2),
            Part(p.GEOM_BOX, (0.006, 0.012 * s, 0.0015), (0, 0, bh + head + 0.0015), dark, collide=False),
        ]
    elif kind == "toy airplane":
        fr, fl = 0.014 * s, 0.11 * s
        parts = [
            Part(p.GEOM_CYLINDER, (fr, fl), (0, 0, 0), c1, q_pitch90),  # type: ignore[arg-type]
            Part(p.GEOM_BOX, (0.02 * s, 0.055 * s, 0.004), (0.005, 0, 0.0), c2),
            Part(p.GEOM_BOX, (0.01 * s, 0.024 * s, 0.003), (-fl / 2 + 0.01, 0, 0.0), c2),
        ]
    elif kind == "toy train":
        hl, hw, hh, cab = 0.05 * s, 0.022 * s, 0.016 * s, 0.02 * s
        parts = [
            Part(p.GEOM_BOX, (hl, hw, hh), (0, 0, hh), c1),
            Part(p.GEOM_BOX, (hl * 0.35, hw, cab / 2), (-hl * 0.6, 0, 2 * hh + cab / 2), c2),
            Part(p.GEOM_CYLINDER, (0.007 * s, cab), (hl * 0.6, 0, 2 * hh + cab / 2), dark),
        ]
    elif kind == "toy dinosaur":
        hh, head = 0.02 * s, 0.018 * s
        parts = [
            Part(p.GEOM_BOX, (0.035 * s, 0.018 * s, hh), (0, 0, hh), c1),
            Part(p.GEOM_BOX, (0.015 * s, 0.012 * s, head / 2), (0.028 * s, 0, 2 * hh + head / 2), c1),
            Part(p.GEOM_BOX, (0.025 * s, 0.008 * s, 0.008 * s), (-0.055 * s, 0, 0.008 * s), _shade(c1, 0.8)),
            Part(
                p.GEOM_BOX, (0.02 * s, 0.019 * s, 0.0015), (-0.005 * s, 0, 2 * hh + 0.0015), c2, collide=False
            ),
        ]
    elif kind == "toy rocket":
        r, ln = 0.017 * s, 0.09 * s
        parts = [
            Part(p.GEOM_CYLINDER, (r, ln), (0, 0, 0), c1, q_pitch90),  # type: ignore[arg-type]
            Part(p.GEOM_SPHERE, (r * 0.98,), (ln / 2, 0, 0), c2),
            Part(p.GEOM_BOX, (0.012 * s, r * 1.6, 0.003), (-ln / 2 + 0.012 * s, 0, -r + 0.003), c2),
        ]
    else:
        raise ValueError(f"unknown toy kind {kind!r}; expected one of {', '.join(TOY_KINDS)}")
    parts, half = _recentre(parts)
    vol = _solid_volume(parts)
    body = build_compound(world, parts, pose, _mass(vol, 300.0))
    return _graspable(world, body, kind, "toy", color, half, vol, 2 * math.pi, category="toys", subkind=kind)


# --------------------------------------------------------------------------------------------
# Towels and plates (Task-N, Task-P)
# --------------------------------------------------------------------------------------------

TOWEL_SIZES: dict[str, tuple[float, float, float]] = {
    # folded towel: half length, half width, half thickness
    "small": (0.045, 0.035, 0.008),
    "medium": (0.052, 0.038, 0.010),
    "large": (0.06, 0.042, 0.012),
}


def towel(
    world: World, rng: np.random.Generator, pose: np.ndarray, color: str, size: str | None = None
) -> SimObject:
    """A folded towel: a thin soft-looking slab with a darker fold line and hem."""
    size = size or str(rng.choice(sorted(TOWEL_SIZES)))
    hl, hw, hh = TOWEL_SIZES[size]
    main = color_rgba(color)
    parts = [
        Part(p.GEOM_BOX, (hl, hw, hh), (0, 0, 0), main),
        Part(p.GEOM_BOX, (0.003, hw, 0.0008), (hl * 0.2, 0, hh + 0.0008), _shade(main, 0.75), collide=False),
        Part(
            p.GEOM_BOX, (hl, 0.004, 0.0008), (0, hw - 0.006, hh + 0.0008), _shade(main, 0.85), collide=False
        ),
    ]
    vol = _solid_volume(parts)
    body = build_compound(world, parts, pose, _mass(vol, 200.0), friction=1.5)
    return _graspable(
        world,
        body,
        f"{color} towel",
        "towel",
        color,
        np.array([hl, hw, hh]),
        vol,
        math.pi,
        category="towels",
        towel_size=size,
    )


def _ring_parts(
    radius: float, thickness: float, height: float, z: float, n: int, rgba: tuple[float, ...]
) -> list[Part]:
    """A polygonal ring of ``n`` wall boxes centred on a circle of ``radius`` at height ``z``."""
    seg = 2 * radius * math.tan(math.pi / n) + thickness * 0.5
    out = []
    for i in range(n):
        a = 2 * math.pi * i / n
        q = tuple(p.getQuaternionFromEuler([0, 0, a]))
        out.append(
            Part(
                p.GEOM_BOX,
                (thickness / 2, seg / 2, height / 2),
                (radius * math.cos(a), radius * math.sin(a), z),
                rgba,
                q,
            )
        )  # type: ignore[arg-type]
    return out


def plate(world: World, pose: np.ndarray, color: str, radius: float, fixed: bool = True) -> SimObject:
    """A round plate (origin = centre of its top face): a disc with a low rim; fixed unless told otherwise."""
    base_h, rim_h, rim_t = 0.006, 0.012, 0.006
    main = color_rgba(color)
    parts = [Part(p.GEOM_CYLINDER, (radius, base_h), (0, 0, -base_h / 2), main)]
    parts += _ring_parts(radius - rim_t / 2, rim_t, rim_h, rim_h / 2, 12, _shade(main, 0.85))
    inner_r = radius - rim_t
    body = build_compound(world, parts, pose, 0.0 if fixed else 0.3, friction=1.5)
    return world.add(
        SimObject(
            body,
            f"{color} plate",
            "plate",
            color=color,
            size=np.array([2 * radius, 2 * radius, base_h + rim_h]),
            volume=_solid_volume(parts),
            symmetry=0.0,
            graspable=False,
            fixed=fixed,
            bottom=base_h,
            inner=np.array([inner_r, inner_r, rim_h]),
            attrs={"round": True, "category": "plates"},
        )
    )


# --------------------------------------------------------------------------------------------
# Containers: wood box, baskets, storage bins, trash bin
# --------------------------------------------------------------------------------------------


def box_container(
    world: World,
    pose: np.ndarray,
    inner: tuple[float, float, float],
    rgba: tuple[float, float, float, float],
    name: str,
    kind: str,
    color: str,
    wall: float = 0.01,
    woven: bool = False,
    fixed: bool = True,
) -> SimObject:
    """An open rectangular container (origin = centre of its floor top); ``woven`` draws a basket look."""
    ix, iy, wall_h = inner[0] / 2, inner[1] / 2, inner[2]
    floor_h = 0.008
    ox, oy = ix + wall, iy + wall
    light = _shade(rgba, 1.4) if sum(rgba[:3]) > 0.4 else (0.3, 0.3, 0.32, 1.0)
    parts = [
        Part(p.GEOM_BOX, (ox, oy, floor_h / 2), (0, 0, -floor_h / 2), rgba),
        Part(p.GEOM_BOX, (wall / 2, oy, wall_h / 2), (ix + wall / 2, 0, wall_h / 2), rgba),
        Part(p.GEOM_BOX, (wall / 2, oy, wall_h / 2), (-ix - wall / 2, 0, wall_h / 2), rgba),
        Part(p.GEOM_BOX, (ix, wall / 2, wall_h / 2), (0, iy + wall / 2, wall_h / 2), rgba),
        Part(p.GEOM_BOX, (ix, wall / 2, wall_h / 2), (0, -iy - wall / 2, wall_h / 2), rgba),
    ]
    if woven:
        # Lighter bands across the floor and along the rims: reads as weave from above.
        n = min(8, max(2, int(inner[0] / 0.05)))
        for k in range(n):
            x = -ix + (k + 0.5) * inner[0] / n
            parts.append(Part(p.GEOM_BOX, (0.004, iy, 0.0006), (x, 0, 0.0006), light, collide=False))
        parts.append(
            Part(p.GEOM_BOX, (ox, 0.003, 0.0008), (0, oy - wall / 2, wall_h + 0.0008), light, collide=False)
        )
        parts.append(
            Part(p.GEOM_BOX, (ox, 0.003, 0.0008), (0, -oy + wall / 2, wall_h + 0.0008), light, collide=False)
        )
    else:
        # Grain lines on the floor.
        for k in range(3):
            y = -iy + (k + 1) * inner[1] / 4
            parts.append(
                Part(p.GEOM_BOX, (ix, 0.002, 0.0006), (0, y, 0.0006), _shade(rgba, 0.8), collide=False)
            )
    body = build_compound(world, parts, pose, 0.0 if fixed else 1.0, friction=1.0)
    return world.add(
        SimObject(
            body,
            name,
            kind,
            color=color,
            size=np.array([2 * ox, 2 * oy, wall_h + floor_h]),
            volume=_solid_volume(parts),
            symmetry=math.pi,
            graspable=False,
            fixed=fixed,
            bottom=floor_h,
            inner=np.array([ix, iy, wall_h]),
            attrs={"round": False},
        )
    )


def brown_wood_box(
    world: World, pose: np.ndarray, inner: tuple[float, float, float] = (0.22, 0.2, 0.05)
) -> SimObject:
    """The brown wood box of Task-I."""
    return box_container(world, pose, inner, BROWN_WOOD, "brown wood box", "box", "brown", wall=0.012)


def black_basket(
    world: World, pose: np.ndarray, inner: tuple[float, float, float] = (0.36, 0.3, 0.08)
) -> SimObject:
    """The black basket of Task-J."""
    return box_container(world, pose, inner, BLACK, "black basket", "basket", "black", wall=0.01, woven=True)


def trash_bin(world: World, pose: np.ndarray, radius: float = 0.16, height: float = 0.13) -> SimObject:
    """The grey trash bin of Task-K (origin = centre of its floor top): a round 12-sided open bin."""
    floor_h, wall = 0.008, 0.01
    parts = [Part(p.GEOM_CYLINDER, (radius + wall, floor_h), (0, 0, -floor_h / 2), _shade(GREY, 0.8))]
    parts += _ring_parts(radius + wall / 2, wall, height, height / 2, 12, GREY)
    parts.append(
        Part(p.GEOM_CYLINDER, (radius * 0.6, 0.0012), (0, 0, 0.0006), _shade(GREY, 0.65), collide=False)
    )
    ro = radius + wall
    body = build_compound(world, parts, pose, 0.0, friction=1.0)
    return world.add(
        SimObject(
            body,
            "grey trash bin",
            "trash bin",
            color="gray",
            size=np.array([2 * ro, 2 * ro, height + floor_h]),
            volume=_solid_volume(parts),
            symmetry=0.0,
            graspable=False,
            fixed=True,
            bottom=floor_h,
            inner=np.array([radius, radius, height]),
            attrs={"round": True},
        )
    )


# Task-M/O storage containers beside the dresser: (name, colour name, woven look)
STORAGE_CONTAINERS: tuple[tuple[str, str, bool], ...] = (
    ("blue plastic bin", "blue", False),
    ("brown wicker basket", "brown", True),
    ("white storage box", "white", False),
    ("green crate", "green", True),
    ("pink toy bin", "pink", False),
    ("orange tub", "orange", False),
)


def storage_container(
    world: World,
    pose: np.ndarray,
    name: str,
    inner: tuple[float, float, float] = (0.2, 0.2, 0.07),
    fixed: bool = True,
) -> SimObject:
    """One of the named ``STORAGE_CONTAINERS`` as an open box."""
    table = {n: (c, w) for n, c, w in STORAGE_CONTAINERS}
    if name not in table:
        raise ValueError(f"unknown container {name!r}; expected one of {', '.join(table)}")
    color, woven = table[name]
    return box_container(
        world, pose, inner, color_rgba(color), name, "container", color, wall=0.01, woven=woven, fixed=fixed
    )


def pantry_basket_rim(world: World, ws_pose: np.ndarray, bounds: np.ndarray) -> SimObject:
    """Low woven walls just outside a workspace region: the pantry basket the towels lie in."""
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hx, hy, t, h = (x1 - x0) / 2, (y1 - y0) / 2, 0.015, 0.03
    wicker = (0.62, 0.45, 0.25, 1.0)
    parts = [
        Part(p.GEOM_BOX, (t / 2, hy + t, h / 2), (hx + t / 2, 0, h / 2), wicker),
        Part(p.GEOM_BOX, (t / 2, hy + t, h / 2), (-hx - t / 2, 0, h / 2), wicker),
        Part(p.GEOM_BOX, (hx, t / 2, h / 2), (0, hy + t / 2, h / 2), wicker),
        Part(p.GEOM_BOX, (hx, t / 2, h / 2), (0, -hy - t / 2, h / 2), wicker),
    ]
    pose = poses.multiply(ws_pose, poses.make_pose([cx, cy, bounds[2, 0]]))
    body = build_compound(world, parts, pose, 0.0)
    return world.add(
        SimObject(
            body,
            "pantry basket",
            "basket",
            color="brown",
            size=np.array([2 * hx + 2 * t, 2 * hy + 2 * t, h]),
            graspable=False,
            fixed=True,
            bottom=0.0,
            attrs={"scenery": True},
        )
    )


# --------------------------------------------------------------------------------------------
# Geometry queries used by the TSR
# --------------------------------------------------------------------------------------------


def local_position(world: World, container: SimObject, point: np.ndarray) -> np.ndarray:
    """A world point in a container's frame (origin = centre of its floor top)."""
    pose = world.pose(container.body)
    rot = np.array(p.getMatrixFromQuaternion(pose[3:].tolist())).reshape(3, 3)
    return rot.T @ (np.asarray(point, dtype=np.float64) - pose[:3])


def point_in_container(world: World, container: SimObject, point: np.ndarray, z_margin: float = 0.03) -> bool:
    """Whether a world ``point`` lies inside ``container``'s interior (up to ``z_margin`` above the rim)."""
    if container.inner is None:
        raise ValueError(f"{container.name} has no interior; only containers can hold objects")
    local = local_position(world, container, point)
    ix, iy, h = (float(v) for v in container.inner)
    if not (-0.005 <= local[2] <= h + z_margin):
        return False
    if container.attrs.get("round"):
        return float(np.hypot(local[0], local[1])) <= ix
    return bool(abs(local[0]) <= ix and abs(local[1]) <= iy)


def object_in_container(world: World, obj: SimObject, container: SimObject, z_margin: float = 0.03) -> bool:
    """Whether ``obj``'s centre lies inside ``container``."""
    return point_in_container(world, container, world.pose(obj.body)[:3], z_margin)


# --------------------------------------------------------------------------------------------
# Layout helpers: non-overlapping spots, container packing, stacking heights, surface texture
# --------------------------------------------------------------------------------------------


_rect_corners = geometry.rect_corners  # the name the layout helpers and their tests use


def rects_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two convex 2-D polygons (k, 2) overlap (separating-axis test)."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


class Layout:
    """Oriented rectangular footprints laid out on one workspace so far (no two overlap)."""

    def __init__(self, bounds: np.ndarray, margin: float = 0.02, clearance: float = 0.015) -> None:
        self.bounds = np.asarray(bounds, dtype=np.float64)
        self.margin, self.clearance = margin, clearance
        self.taken: list[np.ndarray] = []

    def sample(
        self, rng: np.random.Generator, hx: float, hy: float, yaw: float | None = None, tries: int = 400
    ) -> tuple[float, float, float]:
        """A random (x, y, yaw) where a (2 hx, 2 hy) rectangle fits without touching the others."""
        from lovmm.sim.tasks.base import TaskResetError  # lazy: tasks import this module

        b = self.bounds
        for _ in range(tries):
            th = float(rng.uniform(0, 2 * math.pi)) if yaw is None else float(yaw)
            ex = abs(hx * math.cos(th)) + abs(hy * math.sin(th))
            ey = abs(hx * math.sin(th)) + abs(hy * math.cos(th))
            lo_x, hi_x = b[0, 0] + ex + self.margin, b[0, 1] - ex - self.margin
            lo_y, hi_y = b[1, 0] + ey + self.margin, b[1, 1] - ey - self.margin
            if lo_x > hi_x or lo_y > hi_y:
                continue
            x, y = float(rng.uniform(lo_x, hi_x)), float(rng.uniform(lo_y, hi_y))
            c = self.clearance / 2
            rect = _rect_corners(x, y, th, hx + c, hy + c)
            if not any(rects_overlap(rect, other) for other in self.taken):
                self.taken.append(rect)
                return x, y, th
        raise TaskResetError(f"no free spot for a {2 * hx:.2f} x {2 * hy:.2f} m footprint on the workspace")


def shelf_pack(
    inner_hx: float, inner_hy: float, footprints: list[tuple[float, float]], gap: float = 0.008
) -> list[tuple[float, float, float]] | None:
    """Slots (x, y, yaw) in a container frame for footprints (hx, hy), in rows along x; None if they do not fit.

    Each object's long side runs along the container's x axis when it fits that way; rows stack
    along y. The result keeps the input order and is centred in the interior.
    """
    order = sorted(range(len(footprints)), key=lambda i: -max(footprints[i]))
    width = 2 * inner_hx
    rows: list[list[tuple[int, float, float, float]]] = []  # (index, length along x, depth along y, yaw)
    for i in order:
        a, b = (2 * v + gap for v in footprints[i])
        long_, short = max(a, b), min(a, b)
        yaw = 0.0 if a >= b else math.pi / 2
        if long_ > width:
            if short > width:
                return None
            long_, short, yaw = short, long_, yaw + math.pi / 2
        for row in rows:
            if sum(r[1] for r in row) + long_ <= width:
                row.append((i, long_, short, yaw))
                break
        else:
            rows.append([(i, long_, short, yaw)])
    depth = sum(max(r[2] for r in row) for row in rows)
    if depth > 2 * inner_hy:
        return None
    slots: dict[int, tuple[float, float, float]] = {}
    y = -depth / 2
    for row in rows:
        d = max(r[2] for r in row)
        x = -sum(r[1] for r in row) / 2
        for i, ln, _, yaw in row:
            slots[i] = (x + ln / 2, y + d / 2, yaw)
            x += ln
        y += d
    return [slots[i] for i in range(len(footprints))]


def layered_pack(
    inner_hx: float,
    inner_hy: float,
    footprints: list[tuple[float, float]],
    max_layers: int = 1,
    gap: float = 0.008,
) -> list[tuple[float, float, float, int]] | None:
    """``shelf_pack`` in up to ``max_layers`` layers: slots (x, y, yaw, layer) in input order, or None."""
    slots: list[tuple[float, float, float, int]] = []
    remaining = list(range(len(footprints)))
    layer = 0
    while remaining:
        if layer >= max_layers:
            return None
        for k in range(len(remaining), 0, -1):
            packed = shelf_pack(inner_hx, inner_hy, [footprints[i] for i in remaining[:k]], gap)
            if packed is not None:
                slots += [(x, y, yaw, layer) for x, y, yaw in packed]
                remaining = remaining[k:]
                break
        else:
            return None
        layer += 1
    return slots


SURFACE_STYLES = ("bedsheet", "carpet", "wood", "tiles", "wicker", "concrete")


def decorate_surface(
    world: World, ws_pose: np.ndarray, bounds: np.ndarray, style: str, rng: np.random.Generator
) -> int:
    """Visual-only texture on a workspace surface (stripes, weave, tiles, stains): a cluttered, unseen background.

    The patches have no collision shape, so they never touch physics or the suction ray; they lie
    0.5 mm proud of the surface, below anything that rests on it.
    """
    if style not in SURFACE_STYLES:
        raise ValueError(f"unknown surface style {style!r}; expected one of {', '.join(SURFACE_STYLES)}")
    (x0, x1), (y0, y1) = bounds[0], bounds[1]
    hx, hy = (x1 - x0) / 2, (y1 - y0) / 2
    base = {
        "bedsheet": (0.80, 0.78, 0.86, 1.0),
        "carpet": (0.45, 0.22, 0.20, 1.0),
        "wood": (0.62, 0.46, 0.30, 1.0),
        "tiles": (0.74, 0.74, 0.70, 1.0),
        "wicker": (0.62, 0.47, 0.28, 1.0),
        "concrete": (0.55, 0.55, 0.53, 1.0),
    }[style]
    t = 0.00025
    parts: list[Part] = [Part(p.GEOM_BOX, (hx, hy, t), (0, 0, t), base, collide=False)]
    n = MAX_VISUAL_PARTS - 1
    for k in range(n):
        shade = _shade(base, float(rng.uniform(0.85, 1.12)))
        if style in ("wood", "wicker", "bedsheet"):
            # Stripes across the surface: grain, weave or sheet folds, irregularly spaced.
            if style == "bedsheet":
                w = float(rng.uniform(0.01, 0.04))
                yaw = float(rng.uniform(-0.5, 0.5))
                parts.append(
                    Part(
                        p.GEOM_BOX,
                        (hx * 0.9, w / 2, t),
                        (
                            float(rng.uniform(-hx * 0.1, hx * 0.1)),
                            float(rng.uniform(-hy, hy)),
                            3 * t + k * 1e-4,
                        ),
                        shade,
                        tuple(p.getQuaternionFromEuler([0, 0, yaw])),
                        False,
                    )
                )  # type: ignore[arg-type]
            else:
                y = -hy + (k + 0.5) * 2 * hy / n + float(rng.uniform(-0.005, 0.005))
                parts.append(
                    Part(
                        p.GEOM_BOX,
                        (hx, float(rng.uniform(0.002, 0.008)), t),
                        (0, y, 3 * t),
                        shade,
                        collide=False,
                    )
                )
        elif style == "tiles":
            # Grout lines: a grid every ~12 cm.
            if k < 8:
                x = -hx + (k + 1) * 2 * hx / 9
                parts.append(
                    Part(p.GEOM_BOX, (0.002, hy, t), (x, 0, 3 * t), _shade(base, 0.6), collide=False)
                )
            else:
                y = -hy + (k - 7) * 2 * hy / 8
                parts.append(
                    Part(p.GEOM_BOX, (hx, 0.002, t), (0, y, 3 * t), _shade(base, 0.6), collide=False)
                )
        else:
            # Blotches and motifs: random rotated patches (carpet pattern, concrete stains).
            sx, sy = float(rng.uniform(0.02, 0.09)), float(rng.uniform(0.02, 0.09))
            yaw = float(rng.uniform(0, math.pi))
            # Each patch a little higher than the last, so overlapping patches never z-fight.
            pos = (float(rng.uniform(-hx, hx)), float(rng.uniform(-hy, hy)), 3 * t + k * 1e-4)
            accent = (
                _shade((0.85, 0.70, 0.35, 1.0), float(rng.uniform(0.6, 1.1)))
                if style == "carpet" and k % 3 == 0
                else shade
            )
            parts.append(
                Part(
                    p.GEOM_BOX, (sx, sy, t), pos, accent, tuple(p.getQuaternionFromEuler([0, 0, yaw])), False
                )
            )  # type: ignore[arg-type]
    pose = poses.multiply(ws_pose, poses.make_pose([(x0 + x1) / 2, (y0 + y1) / 2, bounds[2, 0]]))
    vis = p.createVisualShapeArray(
        shapeTypes=[pt.geom for pt in parts],
        halfExtents=[list(pt.size) for pt in parts],
        visualFramePositions=[list(pt.pos) for pt in parts],
        visualFrameOrientations=[list(pt.orn) for pt in parts],
        rgbaColors=[list(pt.rgba) for pt in parts],
        physicsClientId=world.cid,
    )
    return p.createMultiBody(0.0, -1, vis, pose[:3].tolist(), pose[3:].tolist(), physicsClientId=world.cid)


def footprint_in_container(
    world: World, container: SimObject, obj: SimObject, inflate: float = 0.0
) -> np.ndarray:
    """Corners (4, 2) of ``obj``'s footprint in ``container``'s floor frame (objects rest flat on the floor)."""
    local = poses.multiply(poses.invert(world.pose(container.body)), world.pose(obj.body))
    yaw = float(geometry.euler_from_quat(local[3:])[2])
    return _rect_corners(
        float(local[0]), float(local[1]), yaw, obj.size[0] / 2 + inflate, obj.size[1] / 2 + inflate
    )


def free_slot_in_container(
    world: World,
    container: SimObject,
    half_xy: tuple[float, float],
    yaws: list[float],
    occupants: list[SimObject],
    clearance: float = 0.008,
    step: float = 0.01,
) -> tuple[float, float, float] | None:
    """A free (x, y, yaw) on a container's floor for a footprint of ``half_xy``, or None.

    Yaws are tried in order; for the first yaw with any free position, the position whose
    centre lies lowest in the world wins (in a tilted container that is the downhill corner,
    so what is placed there barely slides). A round container offers its inscribed square.
    """
    ix, iy = float(container.inner[0]), float(container.inner[1])
    if container.attrs.get("round"):
        ix = iy = ix / math.sqrt(2)
    taken = [footprint_in_container(world, container, o, clearance / 2) for o in occupants]
    cpose = world.pose(container.body)
    hx, hy = half_xy
    for yaw in yaws:
        ex = abs(hx * math.cos(yaw)) + abs(hy * math.sin(yaw)) + clearance / 2
        ey = abs(hx * math.sin(yaw)) + abs(hy * math.cos(yaw)) + clearance / 2
        if ex > ix or ey > iy:
            continue
        best: tuple[float, float, float] | None = None
        best_z = math.inf
        for x in np.arange(-ix + ex, ix - ex + 1e-9, step):
            for y in np.arange(-iy + ey, iy - ey + 1e-9, step):
                rect = _rect_corners(float(x), float(y), yaw, hx + clearance / 2, hy + clearance / 2)
                if any(rects_overlap(rect, t) for t in taken):
                    continue
                z = float(poses.multiply(cpose, poses.make_pose([x, y, 0.0]))[2])
                if z < best_z - 1e-6:
                    best, best_z = (float(x), float(y), float(yaw)), z
        if best is not None:
            return best
    return None
