"""lovmm.eval.studies.se3_tilt: the head's tilt error at the demo's place pixel, or at the model's own choice."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from lovmm.eval.studies import se3_tilt as mod

TASK = "livingroom-carpet-bed-put-block-in-bowl-6dof"


class _Model:
    """Answers the demo's roll and pitch at the demo's pixel, and a 10-degree-off pitch anywhere else;
    its own place pixel is the demo's for even samples and 2 pixels off for odd ones."""

    image_shape, place_fine_shape = (8, 4), None

    def __init__(self, samples):
        self.samples = samples
        self.place = _Place(self)

    def eval(self):
        return self

    def text(self, lang):
        return lang

    def _answer(self, i, px):
        s = self.samples[i]
        off = 0.0 if tuple(px) == tuple(s["place_px"]) else np.radians(10)
        return torch.tensor([[s["place_roll"], s["place_pitch"] + off, s["place_z"]]], dtype=torch.float32)

    def _index(self, img):
        return int(img[0, 0, 0, 0])

    def predict_batch(self, pick_img, place_img, lang, place_fine=None):
        i = self._index(pick_img)
        px = np.array(self.samples[i]["place_px"]) + (0 if i % 2 == 0 else np.array([2, 0]))
        return {"place_px": torch.as_tensor(np.array([px])), "place_rot": torch.tensor([0]), "se3": self._answer(i, px)}


class _Place:
    def __init__(self, model):
        self.model, self.n_rotations, self.se3 = model, 8, object()

    def __call__(self, pick_img, place_img, emb, pick_px, place_px, place_bin, cache, place_fine=None):
        i = self.model._index(pick_img)
        return {"se3": self.model._answer(i, place_px[0].tolist())}


def _samples(n):
    out = []
    for i in range(n):
        img = np.zeros((4, 8, 4), dtype=np.float32)
        img[0, 0, 0] = i  # the sample's index, read back by the fake model
        out.append({"pick_img": img, "place_img": img, "pick_px": np.array([1, 1]), "place_px": np.array([3, 2]),
                    "place_yaw": 0.0, "place_roll": 0.2, "place_pitch": -0.1, "place_z": 0.05,
                    "lang": "put the red block in the bowl", "task": TASK})
    return out


@pytest.fixture
def tilt(monkeypatch):
    samples = _samples(4)
    from lovmm.data import datasets
    from lovmm.models import loading

    monkeypatch.setattr(loading, "load_agent", lambda ckpt: _Model(samples))
    monkeypatch.setattr(datasets, "DemoDataset", lambda *a, **k: samples)
    return mod


def test_at_the_demo_pixel_a_head_that_reads_it_exactly_has_no_error(tilt):
    out = tilt.tilt_errors("x.ckpt", "demos", "val", (TASK,), at="demo")[TASK]
    assert out["steps"] == 4 and out["tilt_deg_median"] == pytest.approx(0.0, abs=1e-3)
    assert out["within_3deg"] == 1.0 and "near_demo" not in out


def test_at_the_transports_pixel_only_steps_near_the_demos_are_scored(tilt):
    out = tilt.tilt_errors("x.ckpt", "demos", "val", (TASK,), at="transport")[TASK]
    # odd samples land 2 model pixels off: left out, and counted in near_demo
    assert out["steps"] == 2 and out["near_demo"] == 0.5
    assert out["tilt_deg_median"] == pytest.approx(0.0, abs=1e-3)
    with pytest.raises(SystemExit, match="--at is 'demo' or 'transport'"):
        tilt.tilt_errors("x.ckpt", "demos", "val", (TASK,), at="nowhere")
