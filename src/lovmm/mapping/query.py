"""Open-vocabulary localisation on the grid map (paper §3.2, after VLMaps).

``localize(map, phrase)`` embeds the workspace phrase together with the scene's other category
names and "other", takes the per-cell argmax of the map embeddings against them (the paper's
``M_c = argmax Q E^T``), keeps the connected regions labelled with the phrase, picks the most
likely one (largest probability mass) and a reachable standing pose facing it.

"Other category names" excludes the category the phrase refers to: the one whose name equals
the phrase, else the longest one whose words all appear in it ("sofa" in "bedroom sofa"),
else the nearest name by text similarity when it is close (``synonym_similarity``). Without
that, the phrase would compete with its own category and lose every cell.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm.geometry import quat_from_euler
from lovmm.mapping.embedders import OTHER, PixelEmbedder
from lovmm.mapping.grid import GridMap
from lovmm.registry import MAP_EMBEDDERS

DEFAULT_ROBOT_RADIUS = 0.36  # the simulated base (0.55 m x 0.45 m) turning on the spot: its half-diagonal
DEFAULT_STANDOFF = (0.45, 0.35, 0.9)  # preferred, min, max distance (m) from the base centre to the region
WALKABLE_REACH = (0.8, 0.5, 1.1)  # preferred, min, max distance (m) from the base centre to a floor region's centre


class QueryError(ValueError):
    """A phrase that matches nothing in the map, or no free place to stand near it."""


@dataclass
class QueryResult:
    """Where a phrase is on the map, and where the robot should stand to work on it."""

    phrase: str
    labels: list[str]  # the label set, phrase first
    referent: str | None  # the scene category the phrase was taken to name (removed from labels)
    label_map: np.ndarray  # (rows, cols) int: argmax label index per cell, -1 unobserved (M_c)
    mask: np.ndarray  # (rows, cols) bool: the chosen region
    center: np.ndarray  # (3,) world x, y and the region's mean top height
    score: float  # mean softmax probability of the phrase over the region
    n_cells: int
    standing_pose: np.ndarray  # (7,) base pose (x, y, 0) + yaw quaternion facing the centre
    standing_xy_yaw: np.ndarray  # (3,) x, y, yaw of the same pose
    candidates: list[dict[str, Any]] = field(default_factory=list)  # every region: cells, score, centre


def _words(text: str) -> set[str]:
    return set(re.findall(r"[a-z0-9]+", text.lower()))


def referent_category(phrase: str, categories: Sequence[str], embed: Any = None, synonym_similarity: float = 0.6) -> str | None:
    """The scene category ``phrase`` names (see the module docstring), or None."""
    norm = " ".join(sorted(_words(phrase)))
    cats = [c for c in categories if c != OTHER]
    for c in cats:
        if " ".join(sorted(_words(c))) == norm:
            return c
    words = _words(phrase)
    subset = [c for c in cats if _words(c) and _words(c) <= words]
    if subset:
        return max(subset, key=lambda c: (len(_words(c)), len(c)))
    if embed is not None and cats:
        e = embed([phrase] + cats)
        sims = e[1:] @ e[0]
        best = int(np.argmax(sims))
        if sims[best] >= synonym_similarity:
            return cats[best]
    return None


def embedder_from_map(grid: GridMap) -> PixelEmbedder:
    """The embedder that built ``grid`` (from its stored spec), for embedding query text."""
    spec = dict(grid.meta.get("embedder") or {"name": "semantic"})
    return MAP_EMBEDDERS.build(spec)


def localize(
    grid: GridMap,
    phrase: str,
    embedder: PixelEmbedder | None = None,
    categories: Sequence[str] | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    standoff: tuple[float, float, float] = DEFAULT_STANDOFF,
    start_xy: Sequence[float] | None = None,
    min_cells: int = 4,
    temperature: float = 0.05,
    merge_distance: float = 0.8,
) -> QueryResult:
    """Find ``phrase``'s region on the map and a free standing pose facing it.

    Regions of the phrase closer than ``merge_distance`` count as one instance (a desk whose
    top is split by the clutter standing on it); ``standoff`` is (preferred, min, max) metres
    between the base centre and the region (for furniture) -- for walkable regions (carpets,
    floor patches) the base stands ``walkable_reach`` from the region centre instead.
    """
    phrase = " ".join(str(phrase).split())
    if not phrase:
        raise QueryError("the query phrase is empty; give a workspace phrase such as 'bedroom sofa'")
    if not len(grid.observed):
        raise QueryError("the map has no observed cells; rebuild it with `lovmm map build`")
    embedder = embedder or embedder_from_map(grid)
    cats = list(categories if categories is not None else grid.meta.get("categories", []))
    referent = referent_category(phrase, cats, embedder.embed_text)
    others = [c for c in cats if c not in (referent, OTHER) and c != phrase]
    labels = [phrase] + others + [OTHER]
    text = embedder.embed_text(labels)  # (L, C), normalised
    # score the distinct embeddings once, then index per cell (cells of one category share a row)
    rows, codes = grid.unique_embeddings()
    emb = rows.astype(np.float32)
    emb /= np.maximum(np.linalg.norm(emb, axis=1, keepdims=True), 1e-12)
    sims = emb @ text.T  # (U, L)
    logits = sims / temperature
    logits -= logits.max(axis=1, keepdims=True)
    prob = np.exp(logits)
    arg = np.argmax(sims, axis=1)[codes]
    prob = (prob[:, 0] / prob.sum(axis=1))[codes]
    n = grid.shape[0] * grid.shape[1]
    label_map = np.full(n, -1, dtype=np.int32)
    label_map[grid.observed] = arg
    prob_map = np.zeros(n, dtype=np.float64)
    prob_map[grid.observed] = prob
    label_map, prob_map = label_map.reshape(grid.shape), prob_map.reshape(grid.shape)
    phrase_cells = label_map == 0
    if merge_distance > 0:
        # parts of one piece of furniture split by clutter on it are one instance
        r = round(merge_distance / 2 / grid.cell_size)
        grown = ndimage.binary_dilation(phrase_cells, structure=np.ones((2 * r + 1, 2 * r + 1), dtype=bool))
        instances, n_regions = ndimage.label(grown, structure=np.ones((3, 3), dtype=bool))
        regions = np.where(phrase_cells, instances, 0)
    else:
        regions, n_regions = ndimage.label(phrase_cells, structure=np.ones((3, 3), dtype=bool))
    if n_regions == 0:
        raise QueryError(
            f"no map cell matches '{phrase}' better than the scene's other categories "
            f"({', '.join(others[:8]) or 'none'}{'...' if len(others) > 8 else ''})"
        )
    idx = np.arange(1, n_regions + 1)
    sizes = ndimage.sum_labels(np.ones(grid.shape), regions, idx)
    mass = ndimage.sum_labels(prob_map, regions, idx)
    candidates = []
    for i, (size, m) in enumerate(zip(sizes, mass), start=1):
        if size < min_cells:
            continue
        rr, cc = np.nonzero(regions == i)
        # the bounding-box centre: clutter on a surface hides cells unevenly, the box does not move
        xy = grid.cell_to_world(np.stack([(rr.min() + rr.max()) / 2, (cc.min() + cc.max()) / 2]))
        candidates.append({"region": i, "cells": int(size), "mass": float(m), "score": float(m / size),
                           "center": [float(xy[0]), float(xy[1])]})
    if not candidates:
        raise QueryError(f"'{phrase}' matches only specks of the map (fewer than {min_cells} connected cells)")
    candidates.sort(key=lambda c: -c["mass"])
    best = candidates[0]
    mask = regions == best["region"]
    heights = grid.height[mask]
    top = float(np.nanmean(heights)) if np.isfinite(heights).any() else 0.0
    center = np.array([best["center"][0], best["center"][1], top])
    walkable = float(grid.obstacle[mask].mean()) < 0.5  # a carpet or floor patch, not furniture
    x, y, yaw = standing_pose(grid, mask, center[:2], robot_radius, standoff, start_xy, walkable)
    return QueryResult(
        phrase=phrase,
        labels=labels,
        referent=referent,
        label_map=label_map,
        mask=mask,
        center=center,
        score=float(best["score"]),
        n_cells=int(best["cells"]),
        standing_pose=np.concatenate([[x, y, 0.0], quat_from_euler(0.0, 0.0, yaw)]),
        standing_xy_yaw=np.array([x, y, yaw]),
        candidates=candidates,
    )


def standing_pose(
    grid: GridMap,
    mask: np.ndarray,
    center_xy: np.ndarray,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    standoff: tuple[float, float, float] = DEFAULT_STANDOFF,
    start_xy: Sequence[float] | None = None,
    walkable: bool = False,
    walkable_reach: tuple[float, float, float] = WALKABLE_REACH,
) -> tuple[float, float, float]:
    """A free base position near ``mask`` (x, y) with the yaw that faces ``center_xy``.

    Candidates are free cells (obstacles inflated by ``robot_radius``); with ``start_xy`` only
    those connected to the start count. Beside furniture, a candidate's distance to the region
    must lie in ``standoff[1:]`` and the best is closest to ``standoff[0]``, then to the centre.
    For a walkable region the distance to its centre must lie in ``walkable_reach[1:]`` and the
    best is closest to ``walkable_reach[0]`` on a long side (across the region's major axis).
    """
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
    return x, y, math.atan2(center_xy[1] - y, center_xy[0] - x)
