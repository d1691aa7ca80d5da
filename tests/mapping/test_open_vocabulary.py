"""A furniture name the map's embedder was never trained on is found by its similarity calibrated on the
map (``query._Scorer.open_label_map``); names it was trained on keep the argmax labelling."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from lovmm.core.grid import GridMap
from lovmm.mapping.embedders import SemanticEmbedder
from lovmm.mapping.query import QueryError, _Scorer, localize
from lovmm.mapping.text import encode_texts

CELL = 0.05
# label, x range, y range (one 6 m x 4 m room; everything but the floor is furniture)
PIECES = [
    ("bed", (0.5, 2.5), (0.5, 2.0)),
    ("table", (3.5, 4.5), (0.5, 1.5)),
    ("counter", (0.3, 3.3), (3.2, 3.8)),  # the real counter
    ("dresser", (4.6, 5.4), (2.8, 3.7)),  # reads "counter": its features lean only a little to "dresser"
]
DRESSER_LEAN = 0.45


class _TrainedOn(SemanticEmbedder):
    """The ground-truth embedder, declaring a learned embedder's training labels."""

    def __init__(self, trained: list[str]) -> None:
        super().__init__()
        self._trained = trained

    def info(self) -> dict[str, Any]:
        return {**super().info(), "trained_labels": self._trained}


TRAINED = ["floor", "wall", "rug", "sofa", "chair", "bed", "table", "counter", "wardrobe", "other"]


def _center(name: str) -> np.ndarray:
    _, (x0, x1), (y0, y1) = next(p for p in PIECES if p[0] == name)
    return np.array([(x0 + x1) / 2, (y0 + y1) / 2])


@pytest.fixture(scope="module")
def room() -> tuple[GridMap, np.ndarray]:
    shape = (round(6.0 / CELL), round(4.0 / CELL))
    X, Y = np.meshgrid((np.arange(shape[0]) + 0.5) * CELL, (np.arange(shape[1]) + 0.5) * CELL, indexing="ij")
    names = ["floor"] + [p[0] for p in PIECES]
    text = encode_texts(names).astype(np.float32)
    label = np.zeros(shape, dtype=np.int64)
    masks = {}
    for i, (name, (x0, x1), (y0, y1)) in enumerate(PIECES, start=1):
        masks[name] = (X >= x0) & (X < x1) & (Y >= y0) & (Y < y1)
        label[masks[name]] = i
    emb = text[label.reshape(-1)].reshape(*shape, -1)
    # per-cell noise, so the similarities vary over each piece as a network's features do
    rng = np.random.default_rng(0)
    emb = emb + 0.02 * rng.standard_normal(emb.shape).astype(np.float32)
    lean = text[names.index("counter")] + DRESSER_LEAN * text[names.index("dresser")]
    emb[masks["dresser"]] = lean / np.linalg.norm(lean) + 0.02 * rng.standard_normal((int(masks["dresser"].sum()), emb.shape[-1]))
    emb /= np.linalg.norm(emb, axis=-1, keepdims=True)
    grid = GridMap(origin=np.zeros(2), cell_size=CELL, shape=shape, observed=np.arange(label.size),
                   embeddings=emb.reshape(-1, emb.shape[-1]).astype(np.float16), obstacle=label > 0, floor=label == 0,
                   color=np.zeros((*shape, 3), dtype=np.uint8),
                   height=np.where(label > 0, 0.6, 0.0).astype(np.float32),
                   meta={"embedder": {"name": "semantic"}, "rooms_source": "floor-plan",
                         "rooms": [{"name": "bedroom", "extent": [[0.0, 6.0], [0.0, 4.0]]}]})
    return grid, masks["dresser"]


def test_the_dresser_cells_read_a_trained_label_of_similar_look(room):
    grid, dresser = room
    labels = TRAINED + ["dresser"]
    label_map, _ = _Scorer(grid, _TrainedOn(TRAINED), 0.05).label_map(labels, labels.index("dresser"))
    # the fixture is what the benchmark saw: the untrained name wins no cell of its own body
    assert (label_map[dresser] == labels.index("counter")).mean() > 0.95
    assert not (label_map == labels.index("dresser")).any()


def test_an_untrained_furniture_name_is_found_by_its_calibrated_similarity(room):
    grid, dresser = room
    q = localize(grid, "the dresser", embedder=_TrainedOn(TRAINED))
    assert q.referent == "dresser" and q.labels[0] == "dresser"
    np.testing.assert_allclose(q.center[:2], _center("dresser"), atol=0.1)
    assert q.mask[dresser].mean() > 0.8 and dresser[q.mask].mean() > 0.9  # the dresser, not the counter
    # a relation's anchor is found the same way (without the calibration the map has no dresser: the
    # table would be found alone, ``anchor_not_found``)
    q2 = localize(grid, "the table by the chest of drawers in the bedroom", embedder=_TrainedOn(TRAINED))
    assert q2.anchor_not_found is None and q2.anchor == "chest of drawers"
    np.testing.assert_allclose(q2.center[:2], _center("table"), atol=0.1)


def test_a_name_the_embedder_was_trained_on_keeps_the_argmax(room):
    grid, dresser = room
    # trained on "dresser" too: the argmax rule applies, and the dresser still reads "counter" on every cell
    with pytest.raises(QueryError, match="matches 'dresser' better than"):
        localize(grid, "the dresser", embedder=_TrainedOn(TRAINED + ["dresser"]))
    # a trained name's region is its argmax region, the dresser's cells included (they read "counter")
    labels = TRAINED + ["dresser"]
    label_map, _ = _Scorer(grid, _TrainedOn(TRAINED), 0.05).label_map(labels, labels.index("counter"))
    q = localize(grid, "the counter", embedder=_TrainedOn(TRAINED))
    np.testing.assert_allclose(q.center[:2], _center("counter"), atol=0.1)
    np.testing.assert_array_equal(q.label_map == 0, label_map == labels.index("counter"))
    assert (q.label_map[dresser] == 0).mean() > 0.95 and not q.mask[dresser].any()  # the larger counter wins
