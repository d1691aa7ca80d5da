"""Where the robot stands to work on a map region: a reachable base pose whose calibrated view holds it.

``standing_pose`` / ``standing_pose_info`` choose the pose (aimed at the region when the view can
hold it, else the best free cell within reach), ``region_rectangle`` fits the region's rectangle and
``aimed_views`` lists the base poses that aim the view at it. Used by ``lovmm.mapping.query.localize``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import ndimage

from lovmm.core.grid import GridMap
from lovmm.errors import LovmmError
from lovmm.geometry import REGION_INSET, VIEW_OFFSET, WORKSPACE_SIZE, base_for_view

DEFAULT_ROBOT_RADIUS = 0.36  # the simulated base (0.55 m x 0.45 m) turning on the spot: its half-diagonal
DEFAULT_STANDOFF = (0.45, 0.35, 0.9)  # preferred, min, max distance (m) from the base centre to the region
WALKABLE_REACH = (0.8, 0.5, 1.1)  # preferred, min, max distance (m) from the base centre to a floor region's centre


class QueryError(LovmmError, ValueError):
    """A phrase that matches nothing in the map, or no free place to stand near it."""


def standing_pose(
    grid: GridMap,
    mask: np.ndarray,
    center_xy: np.ndarray,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    standoff: tuple[float, float, float] = DEFAULT_STANDOFF,
    start_xy: Sequence[float] | None = None,
    walkable: bool = False,
    walkable_reach: tuple[float, float, float] = WALKABLE_REACH,
    aim: bool = True,
) -> tuple[float, float, float]:
    """A free base pose (x, y, yaw) from which the robot's calibrated view holds the region ``mask``.

    Candidates are free cells (obstacles inflated by ``robot_radius``); with ``start_xy`` only
    those connected to the start count. Beside furniture, a candidate's distance to the region
    must lie in ``standoff[1:]`` and the best is closest to ``standoff[0]``, then to the centre.
    For a walkable region the distance to its centre must lie in ``walkable_reach[1:]`` and the
    best is closest to ``walkable_reach[0]`` on a long side (across the region's major axis).

    With ``aim`` (the default) that cell only says from which side to come: the pose returned is
    the continuous one whose view (``geometry.base_for_view``) lies on the region's rectangle
    (``aimed_views``), when its base is free and reachable; else the best cell, facing ``center_xy``.
    """
    return standing_pose_info(grid, mask, center_xy, robot_radius, standoff, start_xy, walkable, walkable_reach,
                              aim)[0]


def standing_pose_info(
    grid: GridMap,
    mask: np.ndarray,
    center_xy: np.ndarray,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    standoff: tuple[float, float, float] = DEFAULT_STANDOFF,
    start_xy: Sequence[float] | None = None,
    walkable: bool = False,
    walkable_reach: tuple[float, float, float] = WALKABLE_REACH,
    aim: bool = True,
) -> tuple[tuple[float, float, float], bool]:
    """``standing_pose`` and whether the pose is the aimed one (False: the best free cell)."""
    free = ~grid.blocked(robot_radius)
    if start_xy is not None:
        comp, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
        sc = grid.world_to_cell(start_xy)
        if grid.in_grid(sc) and comp[sc] > 0:
            free &= comp == comp[sc]
        elif grid.in_grid(sc):
            # the start itself is in an inflated cell: use the free component nearest to it
            _, (ir, ic) = ndimage.distance_transform_edt(~free, return_indices=True)
            free &= comp == comp[ir[sc], ic[sc]]
    rows, cols = np.nonzero(free)
    if not len(rows):
        raise QueryError(f"the map has no free cell for a robot of radius {robot_radius} m")
    xy = grid.cell_to_world(np.stack([rows, cols], axis=1))
    to_center = np.hypot(xy[:, 0] - center_xy[0], xy[:, 1] - center_xy[1])
    if walkable:
        preferred, lo, hi = walkable_reach
        rr, cc = np.nonzero(mask)
        pts = grid.cell_to_world(np.stack([rr, cc], axis=1))
        major = np.array([1.0, 0.0])
        if len(pts) >= 3:
            _, vecs = np.linalg.eigh(np.cov((pts - pts.mean(axis=0)).T))
            major = vecs[:, -1]
        rel = (xy - center_xy) / np.maximum(to_center, 1e-9)[:, None]
        ok = (to_center >= lo) & (to_center <= hi)
        cost = np.abs(to_center - preferred) + 0.5 * np.abs(rel @ major)
        what = f"{lo:.2f}-{hi:.2f} m from the region centre"
    else:
        preferred, lo, hi = standoff
        dist = (ndimage.distance_transform_edt(~mask) * grid.cell_size)[rows, cols]
        ok = (dist >= lo) & (dist <= hi)
        cost = np.abs(dist - preferred) + 0.25 * to_center
        what = f"{lo:.2f}-{hi:.2f} m from the region"
    if not ok.any():
        raise QueryError(
            f"no free cell {what} (robot radius {robot_radius} m)"
            + (" reachable from the start" if start_xy is not None else "")
        )
    cost = np.where(ok, cost, np.inf)
    best = int(np.argmin(cost))
    x, y = float(xy[best, 0]), float(xy[best, 1])
    if aim:
        for pose in aimed_views(grid, mask, (x, y), walkable):
            cell = grid.world_to_cell(pose[:2])
            if grid.in_grid(cell) and free[cell]:
                return (float(pose[0]), float(pose[1]), float(pose[2])), True
    return (x, y, math.atan2(center_xy[1] - y, center_xy[0] - x)), False


def region_rectangle(grid: GridMap, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The smallest rectangle around a region's cell centres: centre (2,), unit axes (2, 2) as rows
    (the long one first) and half-sizes (2,) in metres.

    A cell is labelled with a piece of furniture when any of it lies in the cell, so the piece's
    edge lies somewhere inside the outermost cells: their centres are the unbiased guess of it along
    the grid's axes (within half a cell); a turned piece's jagged edge reaches out to the cells'
    corners, so there the guess lies up to half a cell's diagonal outside.
    """
    rr, cc = np.nonzero(mask)
    if not len(rr):
        raise QueryError("the region has no cells")
    pts = grid.cell_to_world(np.stack([rr, cc], axis=1))

    def fit(theta: float) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        axes = np.array([[math.cos(theta), math.sin(theta)], [-math.sin(theta), math.cos(theta)]])
        proj = pts @ axes.T
        lo, hi = proj.min(axis=0), proj.max(axis=0)
        # area of the rectangle grown by one cell: a single row of cells still has a width
        return float(np.prod(hi - lo + grid.cell_size)), axes, (lo + hi) / 2, (hi - lo) / 2

    coarse = min(np.radians(np.arange(0.0, 90.0, 1.0)), key=lambda t: fit(float(t))[0])
    theta = min(coarse + np.radians(np.arange(-1.0, 1.01, 0.1)), key=lambda t: fit(float(t))[0])
    _, axes, mid, half = fit(float(theta))
    center = mid @ axes
    if half[1] > half[0]:
        axes, half = axes[::-1].copy(), half[::-1].copy()
    return center, axes, half


def aimed_views(grid: GridMap, mask: np.ndarray, approach_xy: Sequence[float], walkable: bool = False,
                square: float = 1.2) -> list[np.ndarray]:
    """Base poses (x, y, yaw) whose calibrated view lies on the region, best first.

    The region's rectangle (``region_rectangle``) gives the sides the robot can stand at: its long
    sides, and its short ones too when it is nearly square (long / short below ``square``). Beside
    furniture the view's near long edge lies ``geometry.REGION_INSET`` inside that side's edge,
    centred along it (where the scenes put a workspace: the front of the seat, the mattress, the
    table top); on a walkable region (a rug, a floor patch) the view is centred on the rectangle.
    The view's x axis (image rows) runs along the side. Sides are ranked by how squarely they face
    ``approach_xy`` (a free standing cell beside the region, which says where the robot can be).
    """
    center, axes, half = region_rectangle(grid, mask)
    sides = [(axes[1], half[1]), (-axes[1], half[1])]  # (outward normal, half-depth across the side)
    if half[0] < square * half[1]:
        sides += [(axes[0], half[0]), (-axes[0], half[0])]
    away = np.asarray(approach_xy[:2], dtype=np.float64) - center
    away /= max(float(np.linalg.norm(away)), 1e-9)
    out = []
    for normal, depth in sorted(sides, key=lambda side: -float(side[0] @ away)):
        view_center = center if walkable else center + normal * (depth - REGION_INSET - WORKSPACE_SIZE[1] / 2)
        view_yaw = math.atan2(-normal[1], -normal[0]) + VIEW_OFFSET[2]
        out.append(base_for_view(view_center, view_yaw))
    return out
