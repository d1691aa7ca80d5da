"""Free-text localisation on the grid map (paper §3.2, after VLMaps).

``localize(map, phrase)`` takes whatever workspace phrase a parser gives ("the couch", "the rug in
the living room", "in front of the bathroom sink", "bedroom floor") and finds its region and a
reachable standing pose facing it:

1. ``parse_phrase`` splits the phrase into a room ("living room", by any spelling
   ``lovmm.lang.vocabulary`` knows), a relation ("in front of", "beside", "next to", "near",
   "by") with its anchor, and the thing named ("rug", "couch"); "floor"/"ground" (or a room
   alone) and "corner" name a place rather than a thing.
2. Every map cell is labelled with its argmax over the fixed generic vocabulary
   (``household_vocabulary.json``) plus "other" -- never over the scene's own labels (the
   paper's ``M_c = argmax Q E^T``); for a learned embedder, over the vocabulary names it was
   trained on (plus the phrase's own category). The thing's regions are the cells of the vocabulary category
   it names: exactly, by an alias ("desk" -> "table") or a synonym the vocabulary lists ("couch",
   "daybed", "chest of drawers", "washbasin": names with a stop word in them are matched before
   stop words go), by its head noun ("pantry basket" -> "basket"), by the head of the closed
   compound it is ("footstool" -> "stool" -> "chair"), or as its nearest name by text similarity
   when that is at least ``synonym_similarity``. A phrase close to no category competes with its
   own text embedding against all of them (the open-vocabulary case). A furniture category
   (kind surface or fixture) the learned embedder was not trained on rarely wins a cell against
   the trained labels (a dresser's cells read "counter"): its cells are those where its margin
   over the trained labels stands ``OPEN_SPREAD`` standard deviations above its mean margin over
   the map's furniture (``_Scorer.open_label_map``).
3. A room in the phrase keeps the regions in the map rooms of the type it names
   (``rooms.room_type``: "guest room" -> bedroom, "study" -> office). The map found those rooms
   itself (``lovmm.mapping.rooms``: free space cut at doorways, each room named by its furniture);
   when no room has that type, the rooms holding any furniture that indicates it are taken
   ("the balcony" on a map that called its balcony, which holds a daybed, a bedroom: the room with
   the plant). A map built with ``rooms="floor-plan"`` holds the scene's floor plan instead (an
   oracle, ``meta["rooms_source"]``). A place is a walkable region (a rug, mat or
   marked floor patch) in the room: "corner" the one nearest a corner of the room (its extent's
   corners, each moved to the room's nearest cell), "floor" the
   most likely one. A relation picks the walkable region next to its anchor ("beside the drawer
   dresser"); so does a phrase naming a fixture (a sink, a dresser: ``kind`` "fixture" in the
   vocabulary) when the map shows such a region next to it.
4. The most likely region (largest probability mass) wins; ``standing_pose`` picks the free side
   to stand at and aims the robot's calibrated view at the region's rectangle from there (the
   view's near edge just inside the furniture's front edge, as the scenes place a workspace).
5. Objects and anchors the map has no region of. An object ("the box in the guest room") is
   often too small or too novel to win any cell: the region is then the surface (sofa, bed,
   table, ...) in the room with the highest probability of the object on its cells, leaving out
   the ``exclude`` regions (the agent gives the instruction's other workspaces: "from the bed to
   the box" says the box is not on the bed); ``QueryResult.support_of`` names the object. A
   relation whose anchor has no region ("the armchair by the window" on a map without windows)
   finds the thing (or the place: "the floor next to the sofa" in a room without one) alone;
   ``QueryResult.anchor_not_found`` names the anchor. A relation nothing
   satisfies within ``ADJACENT`` of the anchor's most likely region takes the candidate nearest any
   region of the anchor, up to ``NEARBY`` ("the sofa by the bed" a metre and a half from it;
   ``QueryResult.relation_relaxed``). "The corner by the sofa" ranks the walkable regions near the
   anchor by their distance to it plus their distance to a room corner.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm.core.grid import GridMap
from lovmm.geometry import quat_from_euler
from lovmm.mapping.embedders import PixelEmbedder
from lovmm.mapping.phrases import parse_phrase, referent_category
from lovmm.mapping.rooms import MapRoom, room_type, rooms_of_map
from lovmm.mapping.standing import DEFAULT_ROBOT_RADIUS, DEFAULT_STANDOFF, QueryError, standing_pose_info
from lovmm.mapping.vocabulary import Vocabulary, load_vocabulary
from lovmm.registry import MAP_EMBEDDERS

ADJACENT = 0.6  # metres: a walkable region this close to an anchor's region is "beside" / "in front of" it
NEARBY = 2.5  # metres: when nothing is ADJACENT, the candidate nearest any region of the anchor, up to this far
# standard deviations above its mean margin over the map's furniture at which an untrained name wins a cell
OPEN_SPREAD = 1.5
FURNITURE_KINDS = ("surface", "fixture")  # vocabulary kinds an untrained name is found by its calibrated similarity



@dataclass
class QueryResult:
    """Where a phrase is on the map, and where the robot should stand to work on it."""

    phrase: str
    labels: list[str]  # the label set, the phrase's thing (or place category) first
    referent: str | None  # the vocabulary category the phrase was taken to name (left out of labels)
    label_map: np.ndarray  # (rows, cols) int: argmax label index per cell, -1 unobserved (M_c)
    mask: np.ndarray  # (rows, cols) bool: the chosen region
    center: np.ndarray  # (3,) world x, y and the region's mean top height
    score: float  # mean softmax probability of the label over the region
    n_cells: int
    standing_pose: np.ndarray  # (7,) base pose (x, y, 0) + yaw quaternion whose view holds the region
    standing_xy_yaw: np.ndarray  # (3,) x, y, yaw of the same pose
    candidates: list[dict[str, Any]] = field(default_factory=list)  # every region: cells, score, centre
    room: str | None = None  # the room the phrase names (None: any)
    room_matches: list[str] = field(default_factory=list)  # the map rooms the phrase's room was taken to mean
    anchor: str | None = None  # the anchor of a relation or fixture the region lies next to
    support_of: str | None = None  # an object the map shows no region of: the region is the surface most likely holding it
    anchor_not_found: str | None = None  # a relation's anchor the map shows no region of: the thing was found alone
    relation_relaxed: bool = False  # nothing was within ADJACENT of the anchor: the nearest candidate (<= NEARBY) won
    walkable: bool = False  # the region is walkable (a rug or floor patch), not furniture
    aimed: bool = False  # the standing pose aims the calibrated view at the region (False: the best free cell)


_EMBEDDERS: dict[str, PixelEmbedder] = {}


def embedder_from_map(grid: GridMap) -> PixelEmbedder:
    """The embedder that built ``grid`` (from its stored spec), for embedding query text.

    A map built with other weights than the ones the spec finds now (the weights file changed) is
    refused: its features are in another space.
    """
    spec = dict(grid.meta.get("embedder") or {"name": "semantic"})
    key = json.dumps(spec, sort_keys=True, default=str)
    embedder = _EMBEDDERS.get(key)
    if embedder is None:  # built once per process: a learned embedder loads its weights file
        embedder = _EMBEDDERS[key] = MAP_EMBEDDERS.build(spec)
    built = (grid.meta.get("embedder_info") or {}).get("sha256")
    now = embedder.info().get("sha256")
    if built and now and built != now:
        raise QueryError(
            f"the map was built with {spec['name']} weights {built}, but {embedder.info().get('weights')} is {now}; "
            f"rebuild the map with `lovmm map build`, or query it with the weights that built it"
        )
    return embedder


def map_rooms(grid: GridMap, embedder: PixelEmbedder | None = None) -> dict[str, MapRoom]:
    """Room name -> room of the map (``rooms.rooms_of_map``): the rooms the map found itself (its
    cells, type and bounding ``extent``), or the floor plan of a map built with
    ``rooms="floor-plan"`` (the oracle). Empty when the map finds none."""
    return {r.name: r for r in rooms_of_map(grid, embedder)}


def _rooms_named(rooms: dict[str, MapRoom], room: str, phrase: str) -> list[MapRoom]:
    """The map rooms a phrase's room word means: a numbered room by its name ("bedroom 2"); else
    those of the word's type ("guest room" -> every bedroom); else, when no room has that type, the
    map rooms holding any furniture that indicates it (their score for it above zero); else a room
    whose name is the word (a floor plan's own names)."""
    if room in rooms and re.search(r"\d$", room):
        return [rooms[room]]
    kind = room_type(room)
    if kind is not None:
        typed = [r for r in rooms.values() if r.type == kind]
        if typed:
            return typed
        held = [r for r in rooms.values() if r.scores.get(kind, 0.0) > 0.0]
        if held:
            return held
    if room in rooms:
        return [rooms[room]]
    kinds = ", ".join(f"{n} ({r.type or 'unnamed'})" if r.type and r.type != n else n for n, r in rooms.items())
    raise QueryError(f"'{phrase}' names the {room}, which this map does not have; its rooms: {kinds}")


class _Scorer:
    """Per-cell label maps of one map for a label set (the distinct embeddings scored once)."""

    def __init__(self, grid: GridMap, embedder: PixelEmbedder, temperature: float) -> None:
        self.grid, self.embedder, self.temperature = grid, embedder, temperature
        rows, self.codes = grid.unique_embeddings()
        emb = rows.astype(np.float32)
        self.emb = emb / np.maximum(np.linalg.norm(emb, axis=1, keepdims=True), 1e-12)

    def label_map(self, labels: list[str], target: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """(rows, cols) argmax label index (-1 unobserved) and probability of ``labels[target]``."""
        text = self.embedder.embed_text(labels)
        sims = self.emb @ text.T  # (U, L)
        logits = sims / self.temperature
        logits -= logits.max(axis=1, keepdims=True)
        prob = np.exp(logits)
        prob = prob[:, target] / prob.sum(axis=1)
        n = self.grid.shape[0] * self.grid.shape[1]
        label_map = np.full(n, -1, dtype=np.int32)
        label_map[self.grid.observed] = np.argmax(sims, axis=1)[self.codes]
        prob_map = np.zeros(n, dtype=np.float64)
        prob_map[self.grid.observed] = prob[self.codes]
        return label_map.reshape(self.grid.shape), prob_map.reshape(self.grid.shape)

    def open_label_map(self, labels: list[str], target: int, allowed: Sequence[int],
                       spread: float = OPEN_SPREAD) -> tuple[np.ndarray, np.ndarray]:
        """``label_map`` for a target name the embedder was never trained on, its similarity calibrated
        on the map itself.

        An untrained name's text direction was never fitted to the pixel features: on its own thing's
        cells it is nearer than on others', yet still behind some trained label of similar look (a
        dresser's cells read "counter"). Its margin on a cell (its similarity minus the best trained
        label's) is compared with the margins it has over the map's furniture -- the obstacle cells
        whose argmax over the other labels is one of ``allowed`` -- and the target's logit is raised by
        the margin that lies ``spread`` standard deviations above their mean: the target wins a
        furniture cell when its margin there stands that far out, and the probability of the target
        is the softmax with the raised logit. Cells other than furniture keep their trained argmax.
        """
        text = self.embedder.embed_text(labels)
        sims = self.emb @ text.T  # (U, L)
        others = np.delete(np.arange(len(labels)), target)
        best_other = others[np.argmax(sims[:, others], axis=1)]
        margin = sims[:, target] - sims[np.arange(len(sims)), best_other]
        observed_obstacle = self.grid.obstacle.reshape(-1)[self.grid.observed]
        furniture_cells = observed_obstacle & np.isin(best_other[self.codes], allowed)  # per observed cell
        n = self.grid.shape[0] * self.grid.shape[1]
        label_map = np.full(n, -1, dtype=np.int32)
        label_map[self.grid.observed] = best_other[self.codes]
        prob_map = np.zeros(n, dtype=np.float64)
        if not furniture_cells.any():
            return label_map.reshape(self.grid.shape), prob_map.reshape(self.grid.shape)
        m = margin[self.codes][furniture_cells]
        shift = -(float(m.mean()) + spread * float(m.std()))
        logits = sims / self.temperature
        logits[:, target] += shift / self.temperature
        logits -= logits.max(axis=1, keepdims=True)
        prob = np.exp(logits)
        prob = prob[:, target] / prob.sum(axis=1)
        cell_prob = np.where(furniture_cells, prob[self.codes], 0.0)
        wins = furniture_cells & (margin[self.codes] + shift > 0)
        observed_labels = label_map[self.grid.observed]
        observed_labels[wins] = target
        label_map[self.grid.observed] = observed_labels
        prob_map[self.grid.observed] = cell_prob
        return label_map.reshape(self.grid.shape), prob_map.reshape(self.grid.shape)


def _regions(grid: GridMap, cells: np.ndarray, prob: np.ndarray, merge_distance: float, min_cells: int,
             room: Sequence[MapRoom] | None) -> tuple[np.ndarray, list[dict[str, Any]]]:
    """Instances of a cell mask (parts closer than ``merge_distance`` merged), largest mass first;
    with ``room``, those whose centre lies in one of its rooms."""
    if merge_distance > 0:
        r = round(merge_distance / 2 / grid.cell_size)
        grown = ndimage.binary_dilation(cells, structure=np.ones((2 * r + 1, 2 * r + 1), dtype=bool))
        instances, n = ndimage.label(grown, structure=np.ones((3, 3), dtype=bool))
        regions = np.where(cells, instances, 0)
    else:
        regions, n = ndimage.label(cells, structure=np.ones((3, 3), dtype=bool))
    out = []
    if n == 0:
        return regions, out
    idx = np.arange(1, n + 1)
    sizes = ndimage.sum_labels(np.ones(grid.shape), regions, idx)
    mass = ndimage.sum_labels(prob, regions, idx)
    for i, (size, m) in enumerate(zip(sizes, mass), start=1):
        if size < min_cells:
            continue
        rr, cc = np.nonzero(regions == i)
        # the bounding-box centre: clutter on a surface hides cells unevenly, the box does not move
        xy = grid.cell_to_world(np.stack([(rr.min() + rr.max()) / 2, (cc.min() + cc.max()) / 2]))
        if room is not None and not any(r.contains(grid, xy) for r in room):
            continue
        out.append({"region": i, "cells": int(size), "mass": float(m), "score": float(m / size),
                    "center": [float(xy[0]), float(xy[1])]})
    out.sort(key=lambda c: -c["mass"])
    return regions, out


def localize(
    grid: GridMap,
    phrase: str,
    embedder: PixelEmbedder | None = None,
    vocabulary: Vocabulary | None = None,
    robot_radius: float = DEFAULT_ROBOT_RADIUS,
    standoff: tuple[float, float, float] = DEFAULT_STANDOFF,
    start_xy: Sequence[float] | None = None,
    min_cells: int = 4,
    temperature: float = 0.05,
    merge_distance: float = 0.8,
    synonym_similarity: float = 0.6,
    exclude: Sequence[np.ndarray] = (),
    aim: bool = True,
) -> QueryResult:
    """Find ``phrase``'s region on the map and a free standing pose facing it (see the module docstring).

    ``exclude``: (rows, cols) masks of regions the phrase cannot mean when it names an object the map
    shows no region of (the agent gives those of the instruction's other workspaces: in "from the
    bed to the box in the guest room" the box is not on the bed); see step 5 of the module docstring.

    Regions closer than ``merge_distance`` count as one instance (a desk whose top is split by
    the clutter standing on it); ``standoff`` is (preferred, min, max) metres between the base
    centre and the region (for furniture) -- for walkable regions (carpets, floor patches) the
    base stands ``WALKABLE_REACH`` from the region centre instead. ``aim`` (default) returns the
    continuous pose whose calibrated view lies on the region from that side (``aimed_views``);
    without it, the best free cell facing the region's centre.
    """
    phrase = " ".join(str(phrase).split())
    if not phrase:
        raise QueryError("the query phrase is empty; give a workspace phrase such as 'bedroom sofa'")
    if not len(grid.observed):
        raise QueryError("the map has no observed cells; rebuild it with `lovmm map build`")
    vocab = vocabulary or load_vocabulary()
    embedder = embedder or embedder_from_map(grid)
    rooms = map_rooms(grid, embedder)
    # the map's own room names parse too (a floor plan's; a map room's type), unnamed map rooms not
    parts = parse_phrase(phrase, [n for n, r in rooms.items() if r.source == "floor-plan" or r.type], vocab)
    if not (parts.thing or parts.place or parts.anchor):
        raise QueryError(f"'{phrase}' names no furniture, place or room; give e.g. 'the sofa' or 'the bedroom floor'")
    room_extent: list[MapRoom] | None = None  # the map rooms the phrase's room means (None: anywhere)
    if parts.room is not None and rooms:
        room_extent = _rooms_named(rooms, parts.room, phrase)
    scorer = _Scorer(grid, embedder, temperature)
    walkable_cats = vocab.of_kind("walkable")
    # a learned embedder competes only with the categories it was trained on: an untrained name's
    # text direction was never fitted, so it would soak up whatever the network has not seen
    trained = embedder.info().get("trained_labels")
    competing = [c for c in vocab.names if not trained or c in trained or c == vocab.other]

    found: dict[str, tuple[str | None, list[str], np.ndarray, np.ndarray, list[dict[str, Any]]]] = {}

    def find(thing: str) -> tuple[str | None, list[str], np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Referent, labels, label map, regions and candidates of a thing's words (scored once per
        query: a relation's anchor is looked at both to see whether the map has it and to use it)."""
        if thing not in found:
            found[thing] = _find(thing)
        return found[thing]

    def _find(thing: str) -> tuple[str | None, list[str], np.ndarray, np.ndarray, list[dict[str, Any]]]:
        referent = referent_category(thing, vocab, embedder.embed_text, synonym_similarity)
        if referent is not None:
            # the phrase names a vocabulary category (itself, an alias, a head noun, or its nearest
            # name by text similarity): that category's cells, against all the others
            labels = competing + ([referent] if referent not in competing else [])
            target = labels.index(referent)
        else:
            # nothing in the vocabulary is close: the phrase's own text competes with every category
            labels, target = [thing] + competing, 0
        if trained and referent is not None and referent not in trained and vocab.kind(referent) in FURNITURE_KINDS:
            # a piece of furniture the embedder was never trained on: its text similarity calibrated on
            # the map's furniture (``_Scorer.open_label_map``), not the argmax against the trained labels
            allowed = [i for i, c in enumerate(labels) if i != target and vocab.kind(c) in (*FURNITURE_KINDS, "object", None)]
            label_map, prob = scorer.open_label_map(labels, target, allowed)
        else:
            label_map, prob = scorer.label_map(labels, target)
        regions, cands = _regions(grid, label_map == target, prob, merge_distance, min_cells, room_extent)
        labels, label_map = _label_first(labels, label_map, target)
        return referent, labels, label_map, regions, cands

    def find_walkable() -> tuple[list[str], np.ndarray, np.ndarray, list[dict[str, Any]]]:
        labels = competing + [c for c in walkable_cats if c not in competing]
        label_map, _ = scorer.label_map(labels)
        cells = np.isin(label_map, [labels.index(c) for c in walkable_cats])
        prob = np.zeros(grid.shape)
        for c in walkable_cats:
            prob += scorer.label_map(labels, labels.index(c))[1]
        regions, cands = _regions(grid, cells, prob, merge_distance, min_cells, room_extent)
        return labels, label_map, regions, cands

    anchor_name = support_of = anchor_not_found = None
    if parts.place is not None or (parts.relation is not None and not parts.thing):
        referent = walkable_cats[0] if walkable_cats else None
        labels, label_map, regions, cands = find_walkable()
        what = f"a {' or '.join(walkable_cats) or 'walkable'} region" + (f" in the {parts.room}" if parts.room else "")
        if not cands:
            raise QueryError(f"no map region is {what} (for '{phrase}')")
        if parts.place == "corner":
            corners = _room_corners(grid, rooms, room_extent)
            for c in cands:
                c["corner_distance"] = float(np.min(np.hypot(corners[:, 0] - c["center"][0], corners[:, 1] - c["center"][1])))
            cands.sort(key=lambda c: c["corner_distance"])
        if parts.relation is not None and parts.place is not None and parts.anchor and not find(parts.anchor)[4]:
            # "the floor next to the sofa" in a room without a sofa: the place alone, as for a thing
            anchor_not_found = parts.anchor
        elif parts.relation is not None and parts.place == "corner":
            # "the corner by the sofa": the corner patch, not whatever floor region touches the sofa;
            # nearness to the anchor and to a room corner count alike
            anchor_name = parts.anchor
            near = _next_to(grid, cands, regions, anchor_name, find, what.removeprefix("a "), phrase)
            if not near[0].get("relaxed"):
                near = _next_to_any(grid, cands, regions, anchor_name, find) or near
            cands = sorted(near, key=lambda c: c["corner_distance"] + c["anchor_distance"])
        elif parts.relation is not None:
            anchor_name = parts.anchor
            cands = _next_to(grid, cands, regions, anchor_name, find, what.removeprefix("a "), phrase)
    else:
        referent, labels, label_map, regions, cands = find(parts.thing)
        if not cands and referent is not None and vocab.kind(referent) == "object":
            # an object (a box) is often too small or too novel to win cells of its own; what holds it is
            # the surface in the room where the map's evidence for it is strongest (other workspaces excluded)
            labels, label_map, regions, cands = _support(grid, scorer, vocab, competing, referent, merge_distance,
                                                         min_cells, room_extent, exclude)
            support_of = referent
        if not cands:
            where = f" in the {parts.room}" if parts.room else ""
            raise QueryError(
                f"no map region{where} matches '{parts.thing}' better than the vocabulary's other categories "
                f"(the phrase was '{phrase}')"
            )
        if parts.relation is not None and not parts.anchor:
            raise QueryError(f"'{phrase}' has a relation without an anchor; give e.g. 'beside the dresser'")
        if parts.relation is not None and not find(parts.anchor)[4]:
            anchor_not_found = parts.anchor  # "the armchair by the window" on a map without windows: the armchair
        elif parts.relation is not None:
            anchor_name = parts.anchor
            cands = _next_to(grid, cands, regions, anchor_name, find, f"'{parts.thing}'", phrase)
        elif referent is not None and vocab.kind(referent) == "fixture":
            # a sink or a dresser: the workspace is the floor patch in front of / beside it, when there is one
            w_labels, w_map, w_regions, w_cands = find_walkable()
            fixture = regions == cands[0]["region"]
            near = _near(grid, w_cands, w_regions, fixture)
            if near:
                anchor_name = parts.thing
                labels, label_map, regions, cands = w_labels, w_map, w_regions, near
    best = cands[0]
    mask = regions == best["region"]
    heights = grid.height[mask]
    top = float(np.nanmean(heights)) if np.isfinite(heights).any() else 0.0
    center = np.array([best["center"][0], best["center"][1], top])
    walkable = float(grid.obstacle[mask].mean()) < 0.5  # a carpet or floor patch, not furniture
    (x, y, yaw), aimed = standing_pose_info(grid, mask, center[:2], robot_radius, standoff, start_xy, walkable,
                                            aim=aim)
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
        candidates=cands,
        support_of=support_of,
        anchor_not_found=anchor_not_found,
        relation_relaxed=bool(best.get("relaxed")),
        room=parts.room,
        room_matches=[r.name for r in room_extent or []],
        anchor=anchor_name,
        walkable=walkable,
        aimed=aimed,
    )


def _support(grid: GridMap, scorer: _Scorer, vocab: Vocabulary, competing: list[str], obj: str, merge_distance: float,
             min_cells: int, room: Sequence[MapRoom] | None, exclude: Sequence[np.ndarray]) -> tuple[list[str], np.ndarray, np.ndarray, list[dict[str, Any]]]:
    """Labels, label map, regions and candidates of the surfaces that may hold ``obj``: every region
    of a surface category (in the room), most likely holder first (the highest probability of
    ``obj`` on its cells), those overlapping an ``exclude`` mask by half or more left out."""
    labels = competing + ([obj] if obj not in competing else [])
    label_map, prob = scorer.label_map(labels, labels.index(obj))
    surfaces = [labels.index(c) for c in vocab.of_kind("surface") if c in labels]
    regions, cands = _regions(grid, np.isin(label_map, surfaces), prob, merge_distance, min_cells, room)
    out = []
    for c in cands:
        mask = regions == c["region"]
        if any(float(np.asarray(e, dtype=bool)[mask].mean()) >= 0.5 for e in exclude):
            continue
        out.append({**c, "object_probability": float(prob[mask].max())})
    out.sort(key=lambda c: -c["object_probability"])
    labels, label_map = _label_first(labels, label_map, labels.index(obj))
    return labels, label_map, regions, out


def _label_first(labels: list[str], label_map: np.ndarray, target: int) -> tuple[list[str], np.ndarray]:
    """``labels`` with ``labels[target]`` moved first and the label map's indices renumbered to match
    (-1, unobserved, stays), as ``QueryResult.labels`` documents."""
    if not target:
        return labels, label_map
    label_map = np.where(label_map == target, 0, np.where((label_map >= 0) & (label_map < target), label_map + 1, label_map))
    return [labels[target]] + labels[:target] + labels[target + 1:], label_map


def _near(grid: GridMap, cands: list[dict[str, Any]], regions: np.ndarray, anchor: np.ndarray,
          within: float = ADJACENT) -> list[dict[str, Any]]:
    """The candidates within ``within`` metres of the anchor mask, nearest first."""
    dist = ndimage.distance_transform_edt(~anchor) * grid.cell_size
    out = []
    for c in cands:
        d = float(dist[regions == c["region"]].min())
        if d <= within:
            out.append({**c, "anchor_distance": round(d, 3)})
    out.sort(key=lambda c: (c["anchor_distance"], -c["mass"]))
    return out


def _next_to(grid: GridMap, cands: list[dict[str, Any]], regions: np.ndarray, anchor: str,
             find: Callable[[str], Any], what: str, phrase: str) -> list[dict[str, Any]]:
    """The candidates next to the most likely region of ``anchor``, nearest first.

    "By", "next to" and "near" are loose in everyday speech ("the sofa by the bed" a metre and a
    half away), and the most likely anchor region need not be the one meant ("the table next to
    the guest bed" when the map's strongest bed is another room's). When no candidate lies within
    ``ADJACENT`` of the most likely anchor region, the candidates nearest to any region of the
    anchor, up to ``NEARBY`` metres, are taken instead (each marked ``"relaxed": True``).
    """
    if not anchor:
        raise QueryError(f"'{phrase}' has a relation without an anchor; give e.g. 'beside the dresser'")
    _, _, _, a_regions, a_cands = find(anchor)
    if not a_cands:
        raise QueryError(f"no map region matches '{anchor}' (the anchor of '{phrase}')")
    near = _near(grid, cands, regions, a_regions == a_cands[0]["region"])
    if near:
        return near
    loose = _next_to_any(grid, cands, regions, anchor, find)
    if not loose:
        raise QueryError(f"no {what} lies within {NEARBY} m of a '{anchor}' (for '{phrase}')")
    return [{**c, "relaxed": True} for c in loose]


def _next_to_any(grid: GridMap, cands: list[dict[str, Any]], regions: np.ndarray, anchor: str,
                 find: Callable[[str], Any]) -> list[dict[str, Any]]:
    """The candidates within ``NEARBY`` of any region of ``anchor`` (nearest first; [] when none)."""
    _, _, _, a_regions, a_cands = find(anchor)
    if not a_cands:
        return []
    return _near(grid, cands, regions, np.isin(a_regions, [c["region"] for c in a_cands]), NEARBY)


def _room_corners(grid: GridMap, rooms: dict[str, MapRoom], room: Sequence[MapRoom] | None) -> np.ndarray:
    """(n, 2) corners of the named rooms (``MapRoom.corners``; every room's when none is named, the
    map's observed extent's when it has no rooms)."""
    chosen = list(room) if room is not None else list(rooms.values())
    if chosen:
        return np.concatenate([r.corners(grid) for r in chosen])
    rr, cc = np.nonzero(grid.floor | grid.obstacle)
    lo = grid.cell_to_world(np.array([rr.min(), cc.min()]))
    hi = grid.cell_to_world(np.array([rr.max(), cc.max()]))
    return np.array([(x, y) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])])


