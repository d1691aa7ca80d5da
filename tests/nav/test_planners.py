"""Every PLANNERS plugin finds valid optimal (or any-angle) paths and reports unreachable goals."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra

from lovmm.nav.planners import NoPathError, line_of_sight, path_length, smooth_path
from lovmm.registry import PLANNERS

OPTIMAL_8_CONNECTED = {"astar", "dijkstra"}


def reference_length(blocked: np.ndarray, start, goal) -> float:
    """Shortest 8-connected path length (no corner cutting) by scipy's Dijkstra, independently."""
    h, w = blocked.shape
    graph = lil_matrix((h * w, h * w))
    for r in range(h):
        for c in range(w):
            if blocked[r, c]:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    nr, nc = r + dr, c + dc
                    if (dr or dc) and 0 <= nr < h and 0 <= nc < w and not blocked[nr, nc]:
                        if dr and dc and (blocked[r, nc] or blocked[nr, c]):
                            continue
                        graph[r * w + c, nr * w + nc] = math.hypot(dr, dc)
    dist = dijkstra(graph.tocsr(), indices=start[0] * w + start[1])
    return float(dist[goal[0] * w + goal[1]])


def assert_valid(blocked, path, start, goal, any_angle):
    assert tuple(path[0]) == start and tuple(path[-1]) == goal
    for a, b in itertools.pairwise(path):
        assert not blocked[a] and not blocked[b]
        if any_angle:
            assert line_of_sight(blocked, a, b)
        else:
            dr, dc = b[0] - a[0], b[1] - a[1]
            assert max(abs(dr), abs(dc)) == 1
            if dr and dc:  # no corner cutting
                assert not blocked[a[0], b[1]] and not blocked[b[0], a[1]]


@pytest.mark.parametrize("name", PLANNERS.names())
def test_open_grid_straight_and_diagonal(name):
    planner = PLANNERS.build(name)
    free = np.zeros((12, 12), dtype=bool)
    path = planner.plan(free, (0, 0), (0, 11))
    assert path_length(path) == pytest.approx(11.0)
    path = planner.plan(free, (0, 0), (11, 11))
    assert path_length(path) == pytest.approx(11 * math.sqrt(2))
    path = planner.plan(free, (0, 0), (11, 5))
    expected = 6 + 5 * math.sqrt(2) if name in OPTIMAL_8_CONNECTED else math.hypot(11, 5)
    assert path_length(path) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("name", PLANNERS.names())
def test_wall_with_a_gap(name):
    blocked = np.zeros((10, 10), dtype=bool)
    blocked[0:8, 5] = True  # a wall, passable only at rows 8-9
    path = PLANNERS.build(name).plan(blocked, (0, 0), (0, 9))
    assert_valid(blocked, path, (0, 0), (0, 9), any_angle=name not in OPTIMAL_8_CONNECTED)
    optimal = reference_length(blocked, (0, 0), (0, 9))
    if name in OPTIMAL_8_CONNECTED:
        assert path_length(path) == pytest.approx(optimal)
    else:
        assert path_length(path) <= optimal + 1e-9
        assert path_length(path) >= 2 * math.hypot(8, 4) - 1e-9  # the straight lines via the gap corner


@pytest.mark.parametrize("name", PLANNERS.names())
@pytest.mark.parametrize("seed", range(4))
def test_random_grids_match_reference(name, seed):
    rng = np.random.default_rng(seed)
    blocked = rng.random((18, 18)) < 0.28
    blocked[0, 0] = blocked[17, 17] = False
    optimal = reference_length(blocked, (0, 0), (17, 17))
    planner = PLANNERS.build(name)
    if not np.isfinite(optimal):
        with pytest.raises(NoPathError, match="not reachable"):
            planner.plan(blocked, (0, 0), (17, 17))
        return
    path = planner.plan(blocked, (0, 0), (17, 17))
    assert_valid(blocked, path, (0, 0), (17, 17), any_angle=name not in OPTIMAL_8_CONNECTED)
    if name in OPTIMAL_8_CONNECTED:
        assert path_length(path) == pytest.approx(optimal)
    else:
        assert path_length(path) <= optimal + 1e-9


@pytest.mark.parametrize("name", PLANNERS.names())
def test_unreachable_and_blocked_goals(name):
    planner = PLANNERS.build(name)
    blocked = np.zeros((8, 8), dtype=bool)
    blocked[:, 4] = True
    with pytest.raises(NoPathError, match="not reachable"):
        planner.plan(blocked, (0, 0), (0, 7))
    with pytest.raises(NoPathError, match="goal cell .* inside"):
        planner.plan(blocked, (0, 0), (3, 4))
    with pytest.raises(NoPathError, match="start cell .* outside"):
        planner.plan(blocked, (-1, 0), (0, 1))


def test_line_of_sight_does_not_clip_corners():
    blocked = np.zeros((3, 3), dtype=bool)
    blocked[0, 1] = True
    assert not line_of_sight(blocked, (0, 0), (1, 1))
    assert line_of_sight(blocked, (1, 0), (1, 2))
    assert line_of_sight(blocked, (2, 0), (1, 2))


def test_smoothing_keeps_the_path_free_and_shorter():
    rng = np.random.default_rng(7)
    blocked = rng.random((30, 30)) < 0.2
    blocked[0, 0] = blocked[29, 29] = False
    path = PLANNERS.build("astar").plan(blocked, (0, 0), (29, 29))
    smooth = smooth_path(blocked, path)
    assert smooth[0] == path[0] and smooth[-1] == path[-1] and len(smooth) < len(path)
    assert all(line_of_sight(blocked, a, b) for a, b in itertools.pairwise(smooth))
    assert path_length(smooth) <= path_length(path) + 1e-9


def test_unknown_planner_lists_the_known_ones():
    from lovmm.registry import RegistryError

    with pytest.raises(RegistryError, match="astar"):
        PLANNERS.build("rrt")
