"""Path planners on a boolean obstacle grid (``PLANNERS`` plugins) and path smoothing.

A planner takes ``blocked`` (rows, cols) bool (True = the robot centre may not be there, i.e.
obstacles already inflated by the robot radius), a start and a goal cell (row, col), and
returns the list of cells from start to goal, or raises ``NoPathError``.

- ``astar``: 8-connected A* with the octile heuristic (admissible and consistent, so paths are
  optimal); diagonal moves may not cut an obstacle corner.
- ``dijkstra``: the same search with a zero heuristic (uniform cost; optimal, slower).
- ``theta-star``: any-angle Theta*: a node may take its grandparent as parent when the straight
  segment is free, giving shorter, straighter paths than the 8-connected ones.

``plan_path(grid_map, start_xy, goal_xy)`` plans on a ``GridMap`` in world coordinates.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence

import numpy as np

from lovmm.mapping.standing import DEFAULT_ROBOT_RADIUS
from lovmm.registry import PLANNERS

SQRT2 = math.sqrt(2.0)
# (drow, dcol, cost)
_MOVES = [(-1, 0, 1.0), (1, 0, 1.0), (0, -1, 1.0), (0, 1, 1.0),
          (-1, -1, SQRT2), (-1, 1, SQRT2), (1, -1, SQRT2), (1, 1, SQRT2)]


class NoPathError(ValueError):
    """No collision-free path between the start and the goal."""


Cell = tuple[int, int]


def _check(blocked: np.ndarray, start: Cell, goal: Cell) -> tuple[np.ndarray, Cell, Cell]:
    blocked = np.asarray(blocked, dtype=bool)
    if blocked.ndim != 2:
        raise ValueError(f"the planning grid must be 2-D (rows, cols), got shape {blocked.shape}")
    start, goal = (int(start[0]), int(start[1])), (int(goal[0]), int(goal[1]))
    for name, c in (("start", start), ("goal", goal)):
        if not (0 <= c[0] < blocked.shape[0] and 0 <= c[1] < blocked.shape[1]):
            raise NoPathError(f"the {name} cell {c} lies outside the {blocked.shape[0]}x{blocked.shape[1]} grid")
        if blocked[c]:
            raise NoPathError(f"the {name} cell {c} is inside an (inflated) obstacle")
    return blocked, start, goal


def line_of_sight(blocked: np.ndarray, a: Cell, b: Cell) -> bool:
    """Whether the straight segment between the centres of cells ``a`` and ``b`` crosses only free cells.

    A grid traversal (Amanatides & Woo) visits every cell the segment passes through; where it
    passes exactly through a cell corner both side cells must be free, so a free line never
    clips an obstacle corner.
    """
    h, w = blocked.shape
    r, c = int(a[0]), int(a[1])
    r1, c1 = int(b[0]), int(b[1])
    if not (0 <= r < h and 0 <= c < w and 0 <= r1 < h and 0 <= c1 < w):
        return False
    if blocked[r, c] or blocked[r1, c1]:
        return False
    dr, dc = r1 - r, c1 - c
    sr, sc = (dr > 0) - (dr < 0), (dc > 0) - (dc < 0)
    adr, adc = abs(dr), abs(dc)
    # parametric distances to the next row / column boundary, in units of the whole segment
    t_dr = 1.0 / adr if adr else math.inf
    t_dc = 1.0 / adc if adc else math.inf
    t_r = 0.5 * t_dr
    t_c = 0.5 * t_dc
    while (r, c) != (r1, c1):
        if abs(t_r - t_c) < 1e-12:
            # through a corner: both neighbours must be free, then step diagonally
            if blocked[r + sr, c] or blocked[r, c + sc]:
                return False
            r += sr
            c += sc
            t_r += t_dr
            t_c += t_dc
        elif t_r < t_c:
            r += sr
            t_r += t_dr
        else:
            c += sc
            t_c += t_dc
        if blocked[r, c]:
            return False
    return True


def path_length(path: Sequence[Cell] | np.ndarray) -> float:
    """Euclidean length of a polyline of cells (in cells)."""
    pts = np.asarray(path, dtype=np.float64)
    return float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0


class GridPlanner:
    """Base class of the planners: ``plan(blocked, start, goal) -> [cells]``."""

    def plan(self, blocked: np.ndarray, start: Cell, goal: Cell) -> list[Cell]:
        """Cells from ``start`` to ``goal`` (both included) avoiding ``blocked`` cells."""
        raise NotImplementedError


def _reconstruct(parent: np.ndarray, w: int, goal_i: int) -> list[Cell]:
    path = []
    i = goal_i
    while i >= 0:
        path.append(divmod(int(i), w))
        i = int(parent[i])
    return path[::-1]


@PLANNERS.register("astar")
class AStarPlanner(GridPlanner):
    """8-connected A* with the octile-distance heuristic, no corner cutting."""

    def __init__(self, heuristic_weight: float = 1.0) -> None:
        if heuristic_weight < 0:
            raise ValueError(f"heuristic_weight must be >= 0 (1 = optimal A*, 0 = Dijkstra), got {heuristic_weight}")
        self.heuristic_weight = float(heuristic_weight)

    def _h(self, r: int, c: int, goal: Cell) -> float:
        dr, dc = abs(r - goal[0]), abs(c - goal[1])
        return self.heuristic_weight * ((dr + dc) + (SQRT2 - 2.0) * min(dr, dc))

    def plan(self, blocked: np.ndarray, start: Cell, goal: Cell) -> list[Cell]:
        blocked, start, goal = _check(blocked, start, goal)
        h, w = blocked.shape
        g = np.full(h * w, np.inf)
        parent = np.full(h * w, -1, dtype=np.int64)
        closed = np.zeros(h * w, dtype=bool)
        s, t = start[0] * w + start[1], goal[0] * w + goal[1]
        g[s] = 0.0
        heap = [(self._h(*start, goal), 0.0, s)]
        while heap:
            _, gi, i = heapq.heappop(heap)
            if closed[i]:
                continue
            if i == t:
                return _reconstruct(parent, w, t)
            closed[i] = True
            r, c = divmod(i, w)
            for dr, dc, cost in _MOVES:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or blocked[nr, nc]:
                    continue
                if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                    continue  # no squeezing diagonally past an obstacle corner
                j = nr * w + nc
                ng = gi + cost
                if ng < g[j] - 1e-12:
                    g[j] = ng
                    parent[j] = i
                    heapq.heappush(heap, (ng + self._h(nr, nc, goal), ng, j))
        raise NoPathError(f"no collision-free path from cell {start} to cell {goal}: the goal is not reachable")


@PLANNERS.register("dijkstra")
class DijkstraPlanner(AStarPlanner):
    """Uniform-cost search (A* without a heuristic)."""

    def __init__(self) -> None:
        super().__init__(heuristic_weight=0.0)


@PLANNERS.register("theta-star")
class ThetaStarPlanner(GridPlanner):
    """Any-angle Theta* (Nash et al. 2007) on the 8-connected grid with a Euclidean heuristic."""

    def plan(self, blocked: np.ndarray, start: Cell, goal: Cell) -> list[Cell]:
        blocked, start, goal = _check(blocked, start, goal)
        h, w = blocked.shape
        g = np.full(h * w, np.inf)
        parent = np.full(h * w, -1, dtype=np.int64)
        closed = np.zeros(h * w, dtype=bool)
        s, t = start[0] * w + start[1], goal[0] * w + goal[1]
        g[s] = 0.0

        def heur(r: int, c: int) -> float:
            return math.hypot(r - goal[0], c - goal[1])

        heap = [(heur(*start), s)]
        while heap:
            _, i = heapq.heappop(heap)
            if closed[i]:
                continue
            if i == t:
                return _reconstruct(parent, w, t)
            closed[i] = True
            r, c = divmod(i, w)
            pi = int(parent[i])
            for dr, dc, cost in _MOVES:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or blocked[nr, nc]:
                    continue
                if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                    continue
                j = nr * w + nc
                if closed[j]:
                    continue
                if pi >= 0 and line_of_sight(blocked, divmod(pi, w), (nr, nc)):
                    pr, pc = divmod(pi, w)
                    cand, par = g[pi] + math.hypot(nr - pr, nc - pc), pi
                else:
                    cand, par = g[i] + cost, i
                if cand < g[j] - 1e-12:
                    g[j] = cand
                    parent[j] = par
                    heapq.heappush(heap, (cand + heur(nr, nc), j))
        raise NoPathError(f"no collision-free path from cell {start} to cell {goal}: the goal is not reachable")


def smooth_path(blocked: np.ndarray, path: Sequence[Cell]) -> list[Cell]:
    """Shortcut a cell path: keep only the cells needed for free straight segments (string pulling)."""
    path = [tuple(map(int, c)) for c in path]
    if len(path) <= 2:
        return path
    out = [path[0]]
    i = 0
    while i < len(path) - 1:
        j = len(path) - 1
        while j > i + 1 and not line_of_sight(blocked, path[i], path[j]):
            j -= 1
        out.append(path[j])
        i = j
    return out


def nearest_free_cell(blocked: np.ndarray, cell: Cell, max_cells: int) -> Cell | None:
    """The free cell nearest to ``cell`` within ``max_cells`` (``cell`` itself when free), or None."""
    h, w = blocked.shape
    r0, c0 = cell
    if 0 <= r0 < h and 0 <= c0 < w and not blocked[r0, c0]:
        return (r0, c0)
    best, best_d = None, math.inf
    for r in range(max(0, r0 - max_cells), min(h, r0 + max_cells + 1)):
        for c in range(max(0, c0 - max_cells), min(w, c0 + max_cells + 1)):
            if not blocked[r, c]:
                d = math.hypot(r - r0, c - c0)
                if d < best_d and d <= max_cells:
                    best, best_d = (r, c), d
    return best


def plan_path(
    grid_map,
    start_xy: Sequence[float],
    goal_xy: Sequence[float],
    planner: str | dict | GridPlanner = "astar",
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    smooth: bool = True,
    snap_start: float = 0.3,
) -> np.ndarray:
    """(n, 2) world waypoints from ``start_xy`` to ``goal_xy`` on a ``GridMap``'s inflated obstacles.

    The first waypoint is ``start_xy`` itself and the last ``goal_xy``. A start inside the
    inflated margin (the robot parked close to furniture) is moved to the nearest free cell
    within ``snap_start`` metres; a blocked goal is an error.
    """
    if not isinstance(planner, GridPlanner):
        planner = PLANNERS.build(planner)
    blocked = grid_map.blocked(robot_radius)
    start = grid_map.world_to_cell(start_xy)
    goal = grid_map.world_to_cell(goal_xy)
    snapped = nearest_free_cell(blocked, start, math.ceil(snap_start / grid_map.cell_size))
    if snapped is None:
        raise NoPathError(
            f"the start ({start_xy[0]:.2f}, {start_xy[1]:.2f}) has no free cell within {snap_start} m "
            f"(robot radius {robot_radius} m)"
        )
    if not grid_map.in_grid(goal) or blocked[goal]:
        raise NoPathError(
            f"the goal ({goal_xy[0]:.2f}, {goal_xy[1]:.2f}) is outside the map's free space "
            f"(obstacles inflated by the robot radius {robot_radius} m)"
        )
    cells = planner.plan(blocked, snapped, goal)
    if smooth:
        cells = smooth_path(blocked, cells)
    pts = grid_map.cell_to_world(np.asarray(cells, dtype=np.float64))
    pts = np.vstack([np.asarray(start_xy[:2], dtype=np.float64)[None], pts[1:-1], np.asarray(goal_xy[:2], dtype=np.float64)[None]])
    return pts
