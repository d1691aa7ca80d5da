"""The map's own rooms: its free space segmented at doorways and narrow passages, named by what the cells hold.

``find_rooms(grid, embedder)`` uses only what the map perceived -- its occupancy layers and its
per-cell features -- never a scene's floor plan:

1. **Free space** is the cells where the floor was seen and no obstacle (``floor & ~obstacle``).
2. **Doorways** are cut first: a free run along a grid axis 0.5-1.6 m long (``DOOR_WIDTH``),
   closed at both ends, with open floor on both sides of it across that axis (within
   ``DOOR_SIDE_REACH``) that runs past it on both ends by ``DOOR_OPEN_MARGIN`` -- a gap in a thin
   wall, not the space between a piece of furniture and a wall (a piece thicker than twice
   ``DOOR_SIDE_REACH`` hides the far side). A room behind a doorway is found however narrow it
   is (the balcony strip behind a living room's door).
3. **Narrow passages** split what is left: the free cells with at least ``CORE_CLEARANCE`` to the
   nearest non-free cell (distance transform) form cores; a core whose clearance peaks at
   ``ROOM_CLEARANCE`` or more seeds a room, and when one free-space piece holds several seeds
   they share it by a watershed on the clearance (rooms meet at the narrowest place between
   them). Pieces under ``MIN_ROOM_AREA`` of free floor join the neighbour they share the most
   border with.
4. Every observed cell (furniture, walls, doorways, and the unobserved holes the map encloses)
   joins the room of its nearest free cell, so a room's mask holds its furniture.

``name_rooms`` labels every cell with its argmax over the household vocabulary (the map's own
embedder against the category names' text embeddings, as ``query.localize`` labels cells) and
scores each room against ``room_vocabulary.json``: per room type, the categories that indicate
it (a bed and a wardrobe: bedroom; a table and a bookshelf: office). ``room_type(word)`` maps a
spoken room name to its type ("guest room" -> "bedroom", "study" -> "office", "lounge" ->
"living room"); a query naming a room means the map rooms of that type.

The scene's floor plan (``MapScene.rooms``) is kept only as a named oracle:
``build_map(..., rooms="floor-plan")`` stores it instead, with ``meta["rooms_source"] =
"floor-plan"`` and ``meta["rooms_oracle"] = True``.
"""

from __future__ import annotations

import functools
import heapq
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm.core.grid import GridMap

ROOM_VOCABULARY_FILE = "room_vocabulary.json"
SOURCES = ("map", "floor-plan")

DOOR_WIDTH = (0.5, 1.6)  # metres: a doorway's free width along its wall (the scenes' doors are 1.3 m)
DOOR_SIDE_REACH = 0.4  # metres across the wall within which open floor must lie on both sides of a doorway
DOOR_OPEN_MARGIN = 0.5  # metres the open floor beside a doorway runs past it (both ends together)
CORE_CLEARANCE = 0.75  # metres: a passage narrower than twice this separates two room cores
ROOM_CLEARANCE = 1.0  # metres: a core whose clearance peaks at this or more is a room's (a 2 m free disc)
PASSAGE_CLEARANCE = 0.15  # metres: free floor narrower than twice this connects no rooms
MIN_ROOM_AREA = 1.5  # square metres of free floor: a smaller piece joins a neighbouring room
FLOOR_PLAN_TOLERANCE = 0.1  # metres: a floor-plan room's extent grown by this (a region's centre on its wall)


# -- the room vocabulary ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class RoomVocabulary:
    """Room types, the words naming them, and the household categories that indicate them."""

    types: tuple[str, ...]
    words: dict[str, str]  # a spoken room name -> its type
    indicators: dict[str, dict[str, float]]  # type -> {category: weight}
    shapes: dict[str, dict[str, float]]  # type -> shape rule for rooms no category names
    footprints: dict[str, float]  # category -> usual area (m^2) of one piece: its evidence is 1 from there on
    noise_m2: float
    min_score: float


def _norm(word: str) -> str:
    return " ".join(re.findall(r"[a-z0-9'-]+", str(word).lower()))


@functools.lru_cache(maxsize=1)
def load_room_vocabulary() -> RoomVocabulary:
    """The package's ``room_vocabulary.json``."""
    data = json.loads(resources.files("lovmm.mapping").joinpath(ROOM_VOCABULARY_FILE).read_text(encoding="utf-8"))
    words: dict[str, str] = {}
    for t, spec in data["types"].items():
        for w in [t, *spec.get("words", [])]:
            w = _norm(w)
            if words.get(w, t) != t:
                raise ValueError(f"{ROOM_VOCABULARY_FILE}: room word {w!r} is listed for both {words[w]!r} and {t!r}")
            words[w] = t
    ev = data.get("evidence", {})
    return RoomVocabulary(
        types=tuple(data["types"]),
        words=words,
        indicators={t: {str(c): float(w) for c, w in s.get("indicators", {}).items()} for t, s in data["types"].items()},
        shapes={t: dict(s["shape"]) for t, s in data["types"].items() if "shape" in s},
        footprints={str(c): float(a) for c, a in data.get("footprint_m2", {}).items()},
        noise_m2=float(ev.get("noise_m2", 0.03)),
        min_score=float(ev.get("min_score", 0.3)),
    )


def room_type(word: str | None) -> str | None:
    """The room type a spoken room name means ("guest room" -> "bedroom", "study" -> "office",
    "lounge" -> "living room", "office room" -> "office"); None for a word the room vocabulary
    does not know. A map room's own name ("bedroom 2") means its type."""
    if not word:
        return None
    w = _norm(word)
    vocab = load_room_vocabulary()
    if w in vocab.words:
        return vocab.words[w]
    base = re.sub(r"\s+\d+$", "", w)  # "bedroom 2": a numbered map room
    return vocab.words.get(base)


# -- rooms -----------------------------------------------------------------------------------------------

@dataclass
class MapRoom:
    """One room of a map: its cells, a bounding extent, its type and the evidence for it."""

    name: str  # unique on the map: its type ("bedroom"), numbered when types repeat ("bedroom 2"); "room" unnamed
    type: str | None  # room type of the room vocabulary (None: nothing names it)
    mask: np.ndarray  # (rows, cols) bool: the room's cells (its free floor, furniture and walls)
    extent: np.ndarray  # (2, 2) [[x0, x1], [y0, y1]] bounding extent of the mask (cell edges)
    source: str = "map"  # "map" (perceived) or "floor-plan" (the scene's annotation: an oracle)
    scores: dict[str, float] = field(default_factory=dict)  # room type -> score of the room's cells
    evidence: dict[str, float] = field(default_factory=dict)  # category -> square metres of the room's cells

    def contains(self, grid: GridMap, xy: Sequence[float]) -> bool:
        """Whether a world point lies in the room (a floor-plan room: its extent, grown by
        ``FLOOR_PLAN_TOLERANCE``; a map room: the cell holding the point is one of its cells)."""
        if self.source == "floor-plan":
            e, tol = self.extent, FLOOR_PLAN_TOLERANCE
            return bool(e[0, 0] - tol <= xy[0] <= e[0, 1] + tol and e[1, 0] - tol <= xy[1] <= e[1, 1] + tol)
        cell = grid.world_to_cell(xy)
        return bool(grid.in_grid(cell) and self.mask[cell])

    def corners(self, grid: GridMap) -> np.ndarray:
        """(4, 2) world corners: a floor-plan room's extent corners; for a map room, the cell of the
        room nearest each corner of its extent (a room that does not fill its box keeps its corners inside)."""
        e = self.extent
        box = np.array([(e[0, i], e[1, j]) for i in (0, 1) for j in (0, 1)])
        if self.source == "floor-plan":
            return box
        rr, cc = np.nonzero(self.mask)
        pts = grid.cell_to_world(np.stack([rr, cc], axis=1))
        return np.array([pts[int(np.argmin(np.hypot(*(pts - b).T)))] for b in box])

    def to_meta(self, grid: GridMap) -> dict[str, Any]:
        """The JSON form ``meta["rooms"]`` stores (a map room's cells as runs of flat indices)."""
        out: dict[str, Any] = {"name": self.name, "type": self.type, "extent": np.round(self.extent, 4).tolist()}
        if self.source == "map":
            out["cells"] = _runs(self.mask)
            out["area_m2"] = round(float(self.mask.sum()) * grid.cell_size**2, 3)
            out["scores"] = {k: round(v, 4) for k, v in self.scores.items()}
            out["evidence"] = {k: round(v, 4) for k, v in self.evidence.items()}
        return out


def _runs(mask: np.ndarray) -> list[list[int]]:
    """[[start, length], ...] runs of True in the row-major flattened mask."""
    flat = np.concatenate([[False], mask.reshape(-1), [False]]).astype(np.int8)
    d = np.diff(flat)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [[int(s), int(e - s)] for s, e in zip(starts, ends)]


def _from_runs(runs: Sequence[Sequence[int]], shape: tuple[int, int]) -> np.ndarray:
    flat = np.zeros(shape[0] * shape[1], dtype=bool)
    for s, n in runs:
        flat[int(s):int(s) + int(n)] = True
    return flat.reshape(shape)


def _extent(grid: GridMap, mask: np.ndarray) -> np.ndarray:
    rr, cc = np.nonzero(mask)
    x0, y0 = grid.origin
    c = grid.cell_size
    return np.array([[x0 + rr.min() * c, x0 + (rr.max() + 1) * c], [y0 + cc.min() * c, y0 + (cc.max() + 1) * c]])


# -- segmentation -----------------------------------------------------------------------------------------

def free_space(grid: GridMap) -> np.ndarray:
    """(rows, cols) bool: cells whose floor was seen and that hold no obstacle."""
    return grid.floor & ~grid.obstacle


def _run_bounds(free: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Per cell, the [start, end) index along ``axis`` of the free run it lies in (undefined off runs)."""
    f = np.moveaxis(free, axis, -1)
    n = f.shape[-1]
    idx = np.broadcast_to(np.arange(n), f.shape)
    # start: the last index at or before i where a run starts; end: the first index after i where it ends
    starts = np.where(f & ~np.concatenate([np.zeros_like(f[..., :1]), f[..., :-1]], axis=-1), idx, -1)
    start = np.maximum.accumulate(starts, axis=-1)
    ends = np.where(f & ~np.concatenate([f[..., 1:], np.zeros_like(f[..., :1])], axis=-1), idx + 1, n + 1)
    end = np.flip(np.minimum.accumulate(np.flip(ends, axis=-1), axis=-1), axis=-1)
    return np.moveaxis(start, -1, axis), np.moveaxis(end, -1, axis)


def _shift(a: np.ndarray, axis: int, k: int, fill: Any) -> np.ndarray:
    """``a`` moved so that out[i] = a[i + k] along ``axis`` (``fill`` where that lies off the grid)."""
    out = np.full_like(a, fill)
    n = a.shape[axis]
    if abs(k) >= n:
        return out
    src = [slice(None)] * a.ndim
    dst = [slice(None)] * a.ndim
    src[axis], dst[axis] = (slice(k, n), slice(0, n - k)) if k > 0 else (slice(0, n + k), slice(-k, n))
    out[tuple(dst)] = a[tuple(src)]
    return out


def doorways(grid: GridMap, free: np.ndarray | None = None) -> np.ndarray:
    """(rows, cols) bool: free cells in a doorway, a gap in a thin wall (see the module docstring).

    A free run along one grid axis, ``DOOR_WIDTH`` long, is a doorway when (1) on both sides of it
    across that axis, within ``DOOR_SIDE_REACH``, a free run spans it and is ``DOOR_OPEN_MARGIN``
    longer (open floor on both sides), and (2) the cells closing it at both ends are thin across
    the axis (free within ``DOOR_SIDE_REACH`` on both sides of them: the ends of wall pieces in
    line with the gap, not a long wall or a bed the run runs into).
    """
    free = free_space(grid) if free is None else free
    cell = grid.cell_size
    lo, hi = (round(w / cell) for w in DOOR_WIDTH)
    reach, margin = max(1, round(DOOR_SIDE_REACH / cell)), round(DOOR_OPEN_MARGIN / cell)
    door = np.zeros_like(free)
    for axis in (0, 1):  # runs along this axis; open floor looked for across it
        start, end = _run_bounds(free, axis)
        length = end - start
        n = free.shape[axis]
        cand = free & (length >= lo) & (length <= hi) & (start > 0) & (end < n)  # closed by cells of the map
        if not cand.any():
            continue
        across = 1 - axis
        opened = []
        thin = np.ones_like(free)
        for side in (-1, 1):
            ok = np.zeros_like(free)
            near_free = np.zeros_like(free)
            for k in range(1, reach + 1):
                f2 = _shift(free, across, side * k, False)
                s2, e2 = _shift(start, across, side * k, 0), _shift(end, across, side * k, 0)
                ok |= f2 & (s2 <= start) & (e2 >= end) & (e2 - s2 >= length + margin)
                near_free |= f2
            opened.append(ok)
            thin &= near_free  # free within reach on this side
        # the cells closing the run at both ends (start - 1 and end along the axis) are thin across it
        s_idx = np.clip(start - 1, 0, n - 1)
        e_idx = np.clip(end, 0, n - 1)
        ends_thin = np.take_along_axis(thin, s_idx, axis=axis) & np.take_along_axis(thin, e_idx, axis=axis)
        door |= cand & opened[0] & opened[1] & ends_thin
    return door


def _clearance(grid: GridMap, free: np.ndarray) -> np.ndarray:
    """Metres from each free cell to the nearest non-free cell (the map's edge counts as one)."""
    return ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1] * grid.cell_size


_N4 = ((-1, 0), (1, 0), (0, -1), (0, 1))


def _watershed(seeds: np.ndarray, clearance: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """Seed labels grown over ``allowed`` cells, widest clearance first (a priority flood; ties by cell order)."""
    labels = seeds.copy()
    rows, cols = labels.shape
    heap: list[tuple[float, int, int]] = []
    for r, c in zip(*np.nonzero(labels)):
        for dr, dc in _N4:
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and allowed[rr, cc] and not labels[rr, cc]:
                heapq.heappush(heap, (-clearance[rr, cc], rr * cols + cc, int(labels[r, c])))
    while heap:
        _, flat, lab = heapq.heappop(heap)
        r, c = divmod(flat, cols)
        if labels[r, c]:
            continue
        labels[r, c] = lab
        for dr, dc in _N4:
            rr, cc = r + dr, c + dc
            if 0 <= rr < rows and 0 <= cc < cols and allowed[rr, cc] and not labels[rr, cc]:
                heapq.heappush(heap, (-clearance[rr, cc], rr * cols + cc, lab))
    return labels


def _merge_small(labels: np.ndarray, min_cells: int) -> np.ndarray:
    """Pieces under ``min_cells`` join the 4-neighbour piece they share the most border with (smallest first)."""
    labels = labels.copy()
    while True:
        ids, sizes = np.unique(labels[labels > 0], return_counts=True)
        small = [(int(s), int(i)) for i, s in zip(ids, sizes) if s < min_cells]
        if not small:
            return labels
        merged = False
        for _, i in sorted(small):
            piece = labels == i
            ring = ndimage.binary_dilation(piece, structure=ndimage.generate_binary_structure(2, 1)) & ~piece
            nb, counts = np.unique(labels[ring & (labels > 0)], return_counts=True)
            if len(nb):
                labels[piece] = int(nb[np.argmax(counts)])  # most shared border; ties: the lower label
                merged = True
                break
        if not merged:  # only isolated small pieces are left: they are no rooms of their own
            for _, i in small:
                labels[labels == i] = 0
            return labels


def segment_rooms(grid: GridMap) -> np.ndarray:
    """(rows, cols) int32 room label per cell (0: no room), labels 1..n in row-major order of first cell.

    Deterministic: the same map gives the same labels (see the module docstring for the steps).
    """
    free = free_space(grid)
    door = doorways(grid, free)
    clearance = _clearance(grid, free)
    # free floor a passage narrower than 2 * PASSAGE_CLEARANCE does not connect (a cell-wide gap where a
    # wall meets the map's edge); doorways cut
    passable = free & ~door & (clearance > PASSAGE_CLEARANCE)
    four = ndimage.generate_binary_structure(2, 1)
    pieces, n = ndimage.label(passable, structure=four)
    cell_area = grid.cell_size**2
    labels = np.zeros(grid.shape, dtype=np.int32)
    next_label = 1
    cores, n_cores = ndimage.label(passable & (clearance >= CORE_CLEARANCE), structure=np.ones((3, 3), bool))
    peaks = np.atleast_1d(ndimage.maximum(clearance, cores, np.arange(1, n_cores + 1))) if n_cores else np.zeros(0)
    for i in range(1, n + 1):
        piece = pieces == i
        seeds_here = [int(j) for j in np.unique(cores[piece & (cores > 0)]) if peaks[j - 1] >= ROOM_CLEARANCE]
        if len(seeds_here) < 2:
            labels[piece] = next_label
            next_label += 1
            continue
        seeds = np.zeros(grid.shape, dtype=np.int32)
        for j in seeds_here:
            seeds[cores == j] = next_label
            next_label += 1
        labels[piece] = _watershed(seeds, clearance, piece)[piece]
    # the rest of the free floor (doorways, the margins along walls) joins the room it opens to
    labels = _watershed(labels, clearance, free)
    labels = _merge_small(labels, max(1, round(MIN_ROOM_AREA / cell_area)))
    # every cell the map encloses joins the room of its nearest free cell
    house = ndimage.binary_fill_holes(grid.floor | grid.obstacle)
    if labels.any():
        _, (ir, ic) = ndimage.distance_transform_edt(labels == 0, return_indices=True)
        labels = np.where(house, labels[ir, ic], 0).astype(np.int32)
    # renumber by first cell, row-major
    ids = [int(v) for v in dict.fromkeys(labels.reshape(-1).tolist()) if v]
    out = np.zeros_like(labels)
    for k, v in enumerate(ids, start=1):
        out[labels == v] = k
    return out


# -- naming ---------------------------------------------------------------------------------------------

def furniture_labels(grid: GridMap, embedder: Any, vocabulary: Any = None) -> tuple[list[str], np.ndarray]:
    """What the map's furniture is: the furniture and object categories of the household vocabulary
    (kinds surface, fixture, object; a learned embedder's: those it was trained on) and the
    (rows, cols) index of the most likely one on every obstacle cell, with the map's own embedder
    against the names' text embeddings (-1 elsewhere, and on cells whose argmax over the whole
    vocabulary, as ``query.localize`` labels cells, is a wall)."""
    from lovmm.mapping.query import _Scorer
    from lovmm.mapping.vocabulary import load_vocabulary

    vocab = vocabulary or load_vocabulary()
    trained = embedder.info().get("trained_labels")
    names = [c for c in vocab.names if not trained or c in trained or c == vocab.other]
    scorer = _Scorer(grid, embedder, 0.05)
    full, _ = scorer.label_map(names)
    structure = [names.index(c) for c in vocab.of_kind("structure") if c in names]
    furniture = [c for c in names if vocab.kind(c) in ("surface", "fixture", "object")]
    if not furniture:
        return [], np.full(grid.shape, -1, dtype=np.int32)
    fmap, _ = scorer.label_map(furniture)
    keep = grid.obstacle & (full >= 0) & ~np.isin(full, structure)
    return furniture, np.where(keep, fmap, -1).astype(np.int32)


def room_scores(evidence: dict[str, float], vocab: RoomVocabulary | None = None) -> dict[str, float]:
    """Room type -> score from a room's furniture areas (square metres): each indicator's weight times
    its evidence (0 up to ``noise_m2``, rising to 1 at the category's usual footprint)."""
    vocab = vocab or load_room_vocabulary()
    out = {}
    for t in vocab.types:
        s = 0.0
        for c, w in vocab.indicators[t].items():
            full = max(vocab.footprints.get(c, 0.5), vocab.noise_m2 + 1e-6)
            s += w * min(1.0, max(0.0, (evidence.get(c, 0.0) - vocab.noise_m2) / (full - vocab.noise_m2)))
        out[t] = float(s)
    return out


def _shape_type(grid: GridMap, mask: np.ndarray, free: np.ndarray, vocab: RoomVocabulary) -> str | None:
    """A type whose shape rule the room's free floor fits (a narrow, long hallway), or None."""
    rr, cc = np.nonzero(mask & free)
    if len(rr) < 3:
        return None
    pts = grid.cell_to_world(np.stack([rr, cc], axis=1))
    _, vecs = np.linalg.eigh(np.cov((pts - pts.mean(axis=0)).T))
    proj = (pts - pts.mean(axis=0)) @ vecs
    width, length = np.ptp(proj, axis=0) + grid.cell_size
    for t, rule in vocab.shapes.items():
        if width <= rule.get("max_width_m", np.inf) and length >= rule.get("min_aspect", 0.0) * width:
            return t
    return None


def name_rooms(grid: GridMap, labels_grid: np.ndarray, furniture: list[str], furniture_map: np.ndarray,
               vocab: RoomVocabulary | None = None) -> list[MapRoom]:
    """Rooms of a label grid (``segment_rooms``) named by their furniture (``furniture_labels``)."""
    vocab = vocab or load_room_vocabulary()
    free = free_space(grid)
    area = grid.cell_size**2
    rooms: list[MapRoom] = []
    for k in range(1, int(labels_grid.max()) + 1):
        mask = labels_grid == k
        if not mask.any():
            continue
        ids, counts = np.unique(furniture_map[mask & (furniture_map >= 0)], return_counts=True)
        evidence = {furniture[int(i)]: float(n) * area for i, n in zip(ids, counts)}
        scores = room_scores(evidence, vocab)
        best = max(vocab.types, key=lambda t: (scores[t], -vocab.types.index(t)))
        rtype = best if scores[best] >= vocab.min_score else _shape_type(grid, mask, free, vocab)
        rooms.append(MapRoom("", rtype, mask, _extent(grid, mask), "map", scores,
                             {c: a for c, a in sorted(evidence.items()) if a >= vocab.noise_m2}))
    seen: dict[str, int] = {}
    for r in rooms:
        base = r.type or "room"
        seen[base] = seen.get(base, 0) + 1
        r.name = base if seen[base] == 1 else f"{base} {seen[base]}"
    return rooms


def find_rooms(grid: GridMap, embedder: Any = None) -> list[MapRoom]:
    """The map's rooms from its own layers and features (``embedder``: the one that built it, by default)."""
    if embedder is None:
        from lovmm.mapping.query import embedder_from_map

        embedder = embedder_from_map(grid)
    labels_grid = segment_rooms(grid)
    if not labels_grid.any():
        return []
    names, furniture_map = furniture_labels(grid, embedder)
    return name_rooms(grid, labels_grid, names, furniture_map)


def floor_plan_rooms(plan: Sequence[Any], grid: GridMap) -> list[MapRoom]:
    """Rooms of a floor plan (``(name, extent)`` pairs or ``{"name", "extent"}`` entries): the oracle."""
    out = []
    xs = grid.origin[0] + (np.arange(grid.shape[0]) + 0.5) * grid.cell_size
    ys = grid.origin[1] + (np.arange(grid.shape[1]) + 0.5) * grid.cell_size
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    tol = FLOOR_PLAN_TOLERANCE
    for entry in plan:
        name, extent = (entry["name"], entry["extent"]) if isinstance(entry, dict) else entry
        e = np.asarray(extent, dtype=np.float64)
        mask = (X >= e[0, 0] - tol) & (X <= e[0, 1] + tol) & (Y >= e[1, 0] - tol) & (Y <= e[1, 1] + tol)
        out.append(MapRoom(str(name).lower(), room_type(str(name)), mask, e, "floor-plan"))
    return out


def rooms_meta(grid: GridMap, rooms: Sequence[MapRoom], source: str) -> dict[str, Any]:
    """The metadata a map stores for its rooms: ``rooms``, ``rooms_source`` and ``rooms_oracle``."""
    if source not in SOURCES:
        raise ValueError(f"rooms source {source!r}: choose {' or '.join(SOURCES)}")
    return {"rooms": [r.to_meta(grid) for r in rooms], "rooms_source": source, "rooms_oracle": source == "floor-plan"}


_DERIVED: dict[int, tuple[Any, list[MapRoom]]] = {}


def rooms_of_map(grid: GridMap, embedder: Any = None) -> list[MapRoom]:
    """The rooms a map's queries use.

    ``meta["rooms_source"] == "floor-plan"``: the stored floor plan (the oracle). ``"map"``: the
    stored map rooms (``build_map`` found them). Otherwise (a map from before rooms were found, or
    one made by hand) they are found now from its layers (``find_rooms``) -- a stored floor plan
    without a source label is not used.
    """
    source = grid.meta.get("rooms_source")
    stored = grid.meta.get("rooms") or []
    if source == "floor-plan":
        return floor_plan_rooms(stored, grid)
    if source == "map":
        return [MapRoom(str(r["name"]), r.get("type"), _from_runs(r["cells"], grid.shape),
                        np.asarray(r["extent"], dtype=np.float64), "map", dict(r.get("scores") or {}),
                        dict(r.get("evidence") or {})) for r in stored]
    key = id(grid)
    hit = _DERIVED.get(key)
    if hit is not None and hit[0]() is grid:
        return hit[1]
    import weakref

    rooms = find_rooms(grid, embedder)
    _DERIVED[key] = (weakref.ref(grid), rooms)
    weakref.finalize(grid, _DERIVED.pop, key, None)
    return rooms
