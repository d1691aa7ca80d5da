"""Every MAP_EMBEDDERS plugin builds and embeds a tiny frame; semantic codes follow the segmentation."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm.mapping.camera import Frame, PinholeCamera
from lovmm.perception.weights import shipped_weights
from lovmm.registry import MAP_EMBEDDERS

TINY_ARGS = {"clip-dense": {"pretrained": None, "input_size": (64, 64)}}


def tiny_frame() -> Frame:
    rng = np.random.default_rng(0)
    seg = np.zeros((12, 16), dtype=np.int32)
    seg[:, 8:] = 3
    seg[0, 0] = -1
    return Frame(
        rgb=rng.integers(0, 255, (12, 16, 3), dtype=np.uint8),
        depth=np.ones((12, 16), dtype=np.float32),
        segmentation=seg,
        pose=np.array([0, 0, 1, 0, 0, 0, 1.0]),
        camera=PinholeCamera(16, 12),
    )


@pytest.mark.parametrize("name", MAP_EMBEDDERS.names())
def test_embedder_builds_and_embeds(name):
    if name == "lseg-tiny" and not shipped_weights().is_file():  # weights not shipped yet (issue 11)
        pytest.xfail("lseg-tiny weights not shipped yet: src/lovmm/perception/weights/lseg_tiny.safetensors")
    emb = MAP_EMBEDDERS.build({"name": name, **TINY_ARGS.get(name, {})})
    emb.prepare({0: "sofa", 3: "table"})
    out = emb.embed(tiny_frame())
    if out.codes is not None:
        assert out.codes.shape == (12, 16)
        assert out.codebook.shape[1] == out.dim
    else:
        assert out.dense.shape[:2] == (12, 16) and np.isfinite(out.dense).all()
    text = emb.embed_text(["sofa", "table"])  # vocabulary names: unit norm in every embedder's space
    assert text.shape == (2, out.dim)
    np.testing.assert_allclose(np.linalg.norm(text, axis=1), 1.0, atol=1e-4)
    assert emb.spec()["name"] == name


def test_embedder_spec_reads_name_and_weights():
    from lovmm.mapping.embedders import EmbedderError, embedder_spec

    assert embedder_spec("semantic") == "semantic"
    assert embedder_spec("lseg-tiny:runs/x.ckpt") == {"name": "lseg-tiny", "weights": "runs/x.ckpt"}
    assert embedder_spec("clip-dense:/w/rn50.pt") == {"name": "clip-dense", "pretrained": "/w/rn50.pt"}
    with pytest.raises(EmbedderError, match="takes no weights path"):
        embedder_spec("semantic:x")
    with pytest.raises(EmbedderError, match="empty"):
        embedder_spec("lseg-tiny:")


def test_semantic_labels_pixels_with_generic_names_never_workspace_phrases():
    emb = MAP_EMBEDDERS.build("semantic")
    emb.prepare({0: "bedroom sofa", 3: "office room desk"})
    assert emb.names == ["other", "sofa", "table"] and emb.info()["oracle"] is True


def test_lseg_tiny_reads_no_segmentation():
    if not shipped_weights().is_file():  # the trained lseg-tiny weights are not in the repository yet (issue 11)
        pytest.xfail("lseg-tiny weights not shipped yet: src/lovmm/perception/weights/lseg_tiny.safetensors")
    emb = MAP_EMBEDDERS.build("lseg-tiny")
    frame = tiny_frame()
    a = emb.embed(frame).dense
    frame.segmentation[:] = 7
    np.testing.assert_array_equal(emb.embed(frame).dense, a)
    assert emb.info()["oracle"] is False


def test_semantic_codes_follow_segmentation():
    emb = MAP_EMBEDDERS.build("semantic")
    emb.prepare({0: "sofa", 3: "table", (5, 2): "cushion"})
    frame = tiny_frame()
    frame.segmentation[5, 5] = 5 + (3 << 24)  # body 5, link 2 (PyBullet's object-and-link encoding)
    frame.segmentation[6, 6] = 7  # a body the scene did not name
    codes = emb.embed(frame).codes
    names = emb.names
    assert names[codes[1, 1]] == "sofa" and names[codes[1, 12]] == "table"
    assert names[codes[5, 5]] == "cushion" and names[codes[6, 6]] == "other"
    assert codes[0, 0] == -1
    # the codebook rows are the text embeddings of the names
    np.testing.assert_allclose(emb.codebook[names.index("table")], emb.embed_text(["table"])[0], atol=1e-5)


def test_semantic_requires_prepare():
    from lovmm.mapping.embedders import EmbedderError

    with pytest.raises(EmbedderError, match="prepare"):
        MAP_EMBEDDERS.build("semantic").embed(tiny_frame())


def test_clip_dense_missing_weights_is_one_clear_error(tmp_path):
    from lovmm.models.weights import PretrainedWeightsError

    with pytest.raises(PretrainedWeightsError, match="does not exist"):
        MAP_EMBEDDERS.build({"name": "clip-dense", "pretrained": str(tmp_path / "nope.pt"), "input_size": (64, 64)})


def test_clip_dense_rejects_bad_input_size():
    from lovmm.mapping.embedders import EmbedderError

    with pytest.raises(EmbedderError, match="multiples of 32"):
        MAP_EMBEDDERS.build({"name": "clip-dense", "pretrained": None, "input_size": (50, 64)})


def test_clip_dense_loads_a_checkpoint_path(tmp_path):
    """Weights given as a safetensors path load into both towers (same features as their source)."""
    from safetensors.torch import save_file

    src = MAP_EMBEDDERS.build({"name": "clip-dense", "pretrained": None, "input_size": (64, 64)})
    path = tmp_path / "clip.safetensors"
    save_file({k: v.contiguous() for k, v in src.model.state_dict().items()}, str(path))
    loaded = MAP_EMBEDDERS.build({"name": "clip-dense", "pretrained": str(path), "input_size": (64, 64)})
    frame = tiny_frame()
    np.testing.assert_allclose(loaded.embed(frame).dense, src.embed(frame).dense, atol=1e-5)
    src_state = src.model.state_dict()
    for key, value in loaded.model.state_dict().items():  # the text tower came along too
        assert np.array_equal(value.numpy(), src_state[key].numpy()), key
    assert loaded.embed_text(["sofa"]).shape == (1, loaded.dim)


def test_semantic_with_another_text_encoder():
    from lovmm.mapping.embedders import EmbedderError

    emb = MAP_EMBEDDERS.build({"name": "semantic", "text_encoder": "hashed-bow"})
    emb.prepare({0: "sofa"})
    assert emb.codebook.shape == (2, 64) and emb.spec()["text_encoder"] == "hashed-bow"
    with pytest.raises(EmbedderError, match="0-d"):
        MAP_EMBEDDERS.build({"name": "semantic", "text_encoder": "none"}).prepare({0: "sofa"})
