"""lseg-tiny-withheld: categories withheld from the pixel embedder's labels, its shipped weights and cards."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from lovmm.mapping.vocabulary import load_vocabulary
from lovmm.perception.data import (MAKER_LABELS, WITHHELD_UNSEEN, FrameDataset, PerceptionDataError, add_furniture,
                                   render_frames)
from lovmm.perception.weights import SHIPPED, file_digest, load_weights, shipped_card, shipped_weights

LAUNDRY = "laundry-bathroom-basket-pack-shoes"  # task J: the unseen scene with a sink, washing machine, dryer, toilet


def _present(frames) -> set[str]:
    return {frames.names[i] for i in np.nonzero(frames.label_counts())[0]}


def test_withheld_categories_are_unseen_scene_only_and_include_the_issue_s_four():
    from lovmm.sim.household_env import OvmmEnv
    from lovmm.task_table import TASK_TABLE

    v = load_vocabulary()
    assert {"sink", "dresser", "basket", "washing machine"} <= set(WITHHELD_UNSEEN) <= set(v.names)
    seen_cats: set[str] = set()
    for spec in (t for t in TASK_TABLE if t.seen and t.letter in "AE"):  # the two seen scenes
        with OvmmEnv(spec.name, "test", 0) as env:
            env.reset()
            seen_cats |= {v.generic_label(c) for c in env.layout.categories.values()}
    assert not seen_cats & set(WITHHELD_UNSEEN)  # no seen scene shows a withheld category


def test_withheld_pixels_are_ignored_never_relabelled():
    """In the unseen laundry-bathroom, the sink, toilet, washing machine and dryer pixels are labelled ...
    until they are withheld: then those very pixels are -1 (no loss), and nothing else changes."""
    v = load_vocabulary()
    kw = dict(seeds=[0], frames_per_episode=6, recolor=0.0, allow_unseen=True)
    plain = render_frames([LAUNDRY], **kw)
    held = render_frames([LAUNDRY], withheld=WITHHELD_UNSEEN, **kw)
    np.testing.assert_array_equal(plain.rgb, held.rgb)  # the same frames
    shown = _present(plain) & set(WITHHELD_UNSEEN)
    assert {"sink", "washing machine"} <= shown
    assert not _present(held) & set(WITHHELD_UNSEEN)
    withheld_idx = [v.names.index(w) for w in WITHHELD_UNSEEN]
    was_withheld = np.isin(plain.labels, withheld_idx)
    assert was_withheld.any()
    assert (held.labels[was_withheld] == -1).all()  # ignored, not "other"
    np.testing.assert_array_equal(held.labels[~was_withheld], plain.labels[~was_withheld])
    assert held.withheld == tuple(WITHHELD_UNSEEN)
    # what the loss sees (the dataset's reduced labels) has no withheld label either
    _, y = FrameDataset(held)[0]
    assert not np.isin(y.numpy(), withheld_idx).any()


def test_extra_furniture_never_builds_a_withheld_piece():
    from lovmm.sim.household_env import OvmmEnv

    v = load_vocabulary()
    assert {"sink", "basket", "dresser", "washing machine"} <= {c for labels in MAKER_LABELS.values() for c in labels}
    built: dict[str, set[str]] = {"all": set(), "withheld": set()}
    for key, withheld in (("all", ()), ("withheld", WITHHELD_UNSEEN)):
        for seed in range(3):
            with OvmmEnv("bedroom-sofa-pack-boxes", "train", seed) as env:
                env.reset()
                extra = add_furniture(env, np.random.default_rng(seed), 10, withheld)
                built[key] |= {v.generic_label(c) for c in extra.values()}
    assert built["all"] & set(WITHHELD_UNSEEN)  # without withholding, 30 pieces show some of them
    assert built["withheld"] and not built["withheld"] & set(WITHHELD_UNSEEN)


def test_training_frames_with_extra_furniture_supervise_no_withheld_category():
    frames = render_frames(["bedroom-sofa-pack-boxes", "livingroom-carpet-bed-pack-shapes"], seeds=[0, 1],
                           frames_per_episode=4, recolor=0.0, extra_furniture=6, withheld=WITHHELD_UNSEEN)
    present = _present(frames)
    assert not present & set(WITHHELD_UNSEEN)
    assert present - {"floor", "wall", "sofa", "chair", "bed", "wardrobe", "rug", "plant", "tv", "tv stand", "box",
                      "block", "bowl", "other"}  # the extra furniture still adds categories


def test_a_withheld_name_outside_the_vocabulary_is_one_line():
    with pytest.raises(PerceptionDataError, match="'bathtub' is not") as info:
        render_frames(["bedroom-sofa-pack-boxes"], seeds=[0], frames_per_episode=1, withheld=["sink", "bathtub"])
    assert "\n" not in str(info.value)


def test_the_module_refuses_a_withheld_category_with_labelled_pixels():
    """The loss's label set comes from the frames' pixel counts; a leak of a withheld label is an error."""
    from types import SimpleNamespace

    from lovmm.perception.module import PixelEmbedderModule

    v = load_vocabulary()
    module = PixelEmbedderModule(widths=(4, 8, 8, 8))
    counts = np.ones(len(v.names))
    counts[v.names.index("dresser")] = 0
    dm = SimpleNamespace(label_counts=counts, label_names=v.names, withheld=("sink", "dresser"))
    module._trainer = SimpleNamespace(datamodule=dm)
    with pytest.raises(ValueError, match="withheld categories sink have labelled pixels"):
        module.setup("fit")
    counts[v.names.index("sink")] = 0
    module.setup("fit")
    present = dict(zip(v.names, module.class_present.tolist()))
    assert not present["sink"] and not present["dresser"] and present["sofa"]


def test_the_withheld_embedder_builds_and_embeds_tiny_inputs():
    from lovmm.mapping.camera import Frame, PinholeCamera, camera_pose
    from lovmm.registry import MAP_EMBEDDERS

    emb = MAP_EMBEDDERS.build("lseg-tiny-withheld")
    assert emb.spec() == {"name": "lseg-tiny-withheld", "weights": None}
    assert emb.info()["weights"] == str(shipped_weights("lseg-tiny-withheld"))
    default = MAP_EMBEDDERS.build("lseg-tiny")
    assert emb.info()["sha256"] != default.info()["sha256"]  # other weights than the default
    h, w = 16, 24
    cam = PinholeCamera(width=w, height=h)
    rng = np.random.default_rng(0)
    depth = rng.uniform(1.0, 3.0, (h, w)).astype(np.float32)
    frame = Frame(rgb=rng.integers(0, 255, (h, w, 3), dtype=np.uint8), depth=depth,
                  segmentation=np.zeros((h, w), dtype=np.int32),
                  pose=camera_pose(np.array([1.0, 1.0, 1.0]), 0.3, math.radians(30)), camera=cam)
    out = emb.embed(frame)
    assert out.dense.shape == (h, w, emb.dim) and np.isfinite(out.dense).all()
    np.testing.assert_allclose(np.linalg.norm(out.dense, axis=-1), 1.0, atol=1e-4)
    # the text side embeds a withheld word like any other (its own direction, not a trained label's)
    t = emb.embed_text(["sink", "wardrobe", "the washing machine"])
    assert t.shape == (3, emb.dim) and (np.linalg.norm(t, axis=1) > 0.5).all()
    assert float(t[0] @ t[1]) < 0.9 * float(np.linalg.norm(t[0]) * np.linalg.norm(t[1]))
    with torch.no_grad():  # the network on a tiny batch
        y = emb.net(torch.zeros(2, 7, 8, 12))
    assert y.shape == (2, emb.dim, 2, 3)


def test_shipped_cards_name_each_embedder_s_training_categories():
    for name in SHIPPED:
        card = shipped_card(name)
        _, info = load_weights(shipped_weights(name))
        assert card["embedder"] == name and card["sha256"] == file_digest(shipped_weights(name))
        assert card["trained_categories"] == info["trained_labels"] and card["steps"] == info["steps"]
        assert card["command"] == info["command"]
    default, held = shipped_card("lseg-tiny"), shipped_card("lseg-tiny-withheld")
    # the default was trained on the unseen scenes' sink, dresser, basket and washing machine ...
    assert {"sink", "dresser", "basket", "washing machine"} <= set(default["trained_categories"])
    assert default["withheld_categories"] == []
    # ... the withheld embedder on none of its withheld categories, which its weights' metadata lists too
    assert held["withheld_categories"] == list(WITHHELD_UNSEEN)
    assert not set(held["trained_categories"]) & set(WITHHELD_UNSEEN)
    _, info = load_weights(shipped_weights("lseg-tiny-withheld"))
    assert info["withheld_labels"] == list(WITHHELD_UNSEEN) and not set(info["trained_labels"]) & set(WITHHELD_UNSEEN)
    assert "lseg_tiny_withheld.yaml" in held["command"] and held["steps"] == default["steps"] == 500
    assert held["trained_on"].startswith(default["trained_on"])  # the same data but for the withheld labels
    assert shipped_weights("lseg-tiny-withheld").stat().st_size < 5_000_000


def test_build_map_with_the_withheld_embedder_records_it():
    import pybullet as p

    from lovmm.mapping import build_map, localize
    from lovmm.registry import SCENES

    client = p.connect(p.DIRECT)
    try:
        layout = SCENES.build("bedroom-a").load(client)
        grid = build_map(layout, embedder="lseg-tiny-withheld", scene_name="bedroom-a")
    finally:
        p.disconnect(client)
    assert grid.meta["embedder"]["name"] == "lseg-tiny-withheld"
    info = grid.meta["embedder_info"]
    assert info["oracle"] is False and info["withheld_labels"] == list(WITHHELD_UNSEEN)
    q = localize(grid, "the sofa in the bedroom")  # a training category of a seen scene
    assert layout.workspaces["bedroom sofa"].observed_from(q.standing_xy_yaw), q.standing_xy_yaw
