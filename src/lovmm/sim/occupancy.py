"""Ground-truth occupancy of a household scene: the grid the oracle plans on.

``occupancy_map(layout, world)`` rasterises the scene's obstacles and the task's objects into a
``GridMap`` (no embeddings); floor cells are those inside a room or in a doorway between two.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from lovmm.core.grid import GridMap
from lovmm.sim.scenes.base import SceneLayout
from lovmm.sim.world import World

GRID_CELL = 0.05  # m, the ground-truth grid's cell size


def occupancy_map(layout: SceneLayout, world: World, exclude: set[int] | None = None,
                  cell: float = GRID_CELL) -> GridMap:
    """A ``GridMap`` whose obstacle layer rasterises the scene's obstacles and the task objects.

    This is the ground truth the oracle plans on (no embeddings); floor cells are those inside
    a room, so doorways connect rooms and everything outside them counts as unknown.
    """
    ext = layout.floor_extent
    origin = ext[:, 0] - 0.2
    shape = (math.ceil((ext[0, 1] - ext[0, 0] + 0.4) / cell), math.ceil((ext[1, 1] - ext[1, 0] + 0.4) / cell))
    xs = origin[0] + (np.arange(shape[0]) + 0.5) * cell
    ys = origin[1] + (np.arange(shape[1]) + 0.5) * cell
    floor = np.zeros(shape, dtype=bool)
    for room in layout.rooms:
        e = room.extent
        floor[np.ix_((xs >= e[0, 0]) & (xs <= e[0, 1]), (ys >= e[1, 0]) & (ys <= e[1, 1]))] = True
    obstacle = np.zeros(shape, dtype=bool)
    bodies = set(layout.obstacle_ids) | {b for b, o in world.objects.items()}
    for body in bodies - (exclude or set()):
        lo, hi = p.getAABB(body, physicsClientId=world.cid)
        if hi[2] < 0.03 or lo[2] > 1.5:
            continue
        rows = (xs + cell / 2 > lo[0]) & (xs - cell / 2 < hi[0])
        cols = (ys + cell / 2 > lo[1]) & (ys - cell / 2 < hi[1])
        obstacle[np.ix_(rows, cols)] = True
    # wall openings between rooms (doorways) are floor; the walls themselves are obstacles
    floor = floor | obstacle | _doorways(layout, xs, ys)
    known = np.flatnonzero(floor)
    color = np.where(obstacle[..., None], 70, np.where(floor[..., None], 215, 0)).astype(np.uint8).repeat(3, axis=2)
    return GridMap(
        origin=origin.astype(np.float64), cell_size=cell, shape=shape, observed=known.astype(np.int64),
        embeddings=np.zeros((len(known), 1), dtype=np.float16), obstacle=obstacle, floor=floor,
        color=color, height=np.full(shape, np.nan, dtype=np.float32),
        meta={"scene": layout.name, "ground_truth": True},
    )


def _doorways(layout: SceneLayout, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Cells in the thin gap between two adjacent rooms' extents (where their shared wall and its
    doorways stand), as floor; the wall segments themselves stay obstacles."""
    gap = np.zeros((len(xs), len(ys)), dtype=bool)
    rooms = layout.rooms
    for i, a in enumerate(rooms):
        for b in rooms[i + 1:]:
            for axis in (0, 1):
                lo_room, hi_room = (a, b) if a.extent[axis, 1] <= b.extent[axis, 0] else (b, a)
                g0, g1 = lo_room.extent[axis, 1], hi_room.extent[axis, 0]
                if not 0 <= g1 - g0 <= 0.3:
                    continue
                other = 1 - axis
                o0 = max(a.extent[other, 0], b.extent[other, 0])
                o1 = min(a.extent[other, 1], b.extent[other, 1])
                if o1 <= o0:
                    continue
                along = (xs, ys)[axis]
                across = (xs, ys)[other]
                m_along = (along >= g0 - 0.05) & (along <= g1 + 0.05)
                m_across = (across >= o0) & (across <= o1)
                gap |= np.outer(m_along, m_across) if axis == 0 else np.outer(m_across, m_along)
    return gap
