"""LightningModules: batched training steps, act(), checkpoints and bad-input errors."""

from __future__ import annotations

import math

import lightning as L
import numpy as np
import pytest
import torch
from model_fixtures import (
    TINY_IMAGE_ONLY,
    TINY_MODEL,
    TINY_SE3,
    TINY_SHAPE,
    TINY_STREAM,
    RandomSamples,
    random_batch,
    random_observation,
)
from torch.utils.data import DataLoader

from lovmm import geometry
from lovmm.models import CheckpointMismatchError, LOVMMModule, PickModule, PlaceModule, SE3Module, load_agent
from lovmm.registry import RegistryError


def tiny_lovmm(**kw) -> LOVMMModule:
    args = {"stream": TINY_STREAM, **TINY_MODEL, "se3": TINY_SE3, **kw}
    return LOVMMModule(**args)


@pytest.mark.parametrize("crop", ["feature", "input"])
@pytest.mark.parametrize("se3", [TINY_SE3, None])
def test_lovmm_training_step_batched(crop: str, se3) -> None:
    model = tiny_lovmm(crop={"name": crop}, se3=se3)
    batch = random_batch(3)
    loss = model.training_step(batch, 0)
    assert loss.ndim == 0 and torch.isfinite(loss)
    loss.backward()
    trained = [n for n, p in model.named_parameters() if p.requires_grad]
    no_grad = [n for n, p in model.named_parameters() if p.requires_grad and p.grad is None]
    assert trained and not no_grad, f"parameters without gradient: {no_grad[:5]}"


def test_each_module_trains_its_head() -> None:
    batch = random_batch(2)
    for module in (
        PickModule(TINY_STREAM, image_shape=TINY_SHAPE),
        PlaceModule(TINY_STREAM, n_rotations=8, crop_size=16, image_shape=TINY_SHAPE),
        SE3Module(TINY_STREAM, n_rotations=8, crop_size=16, se3=TINY_SE3, image_shape=TINY_SHAPE),
    ):
        loss = module.training_step(batch, 0)
        loss.backward()
        assert torch.isfinite(loss)
        assert isinstance(module.configure_optimizers(), torch.optim.Adam)
        assert module.configure_optimizers().param_groups[0]["lr"] == 1e-4


def test_place_uses_pick_image_for_query_and_place_image_for_key() -> None:
    model = tiny_lovmm().eval()
    batch = random_batch(2)
    lang = model.text(batch["lang"])
    kw = dict(pick_px=batch["pick_px"], place_px=batch["place_px"], place_bin=torch.tensor([0, 3]))
    with torch.no_grad():
        base = model.place(batch["pick_img"], batch["place_img"], lang, **kw)["place_logits"]
        # changing only the place image far from the pick changes the key features
        other_place = batch["place_img"].clone()
        other_place[:, :3] = 1 - other_place[:, :3]
        new_key = model.place(batch["pick_img"], other_place, lang, **kw)["place_logits"]
        # changing the pick image changes the query crop
        other_pick = batch["pick_img"].clone()
        other_pick[:, :3] = 1 - other_pick[:, :3]
        new_query = model.place(other_pick, batch["place_img"], lang, **kw)["place_logits"]
    assert not torch.allclose(base, new_key)
    assert not torch.allclose(base, new_query)
    # and a batch of differing pick/place images trains
    model.train()
    model.training_step(batch, 0).backward()


def test_language_changes_the_prediction() -> None:
    model = tiny_lovmm().eval()
    img = random_batch(1)["pick_img"]
    with torch.no_grad():
        a = model.predict_batch(img, img, ["pack the red block"])["pick_logits"]
        b = model.predict_batch(img, img, ["stack the green cups"])["pick_logits"]
    assert not torch.allclose(a, b)


@pytest.mark.parametrize("se3", [TINY_SE3, None])
@pytest.mark.parametrize("cross_workspace", [False, True])
def test_act_returns_poses_in_range(se3, cross_workspace: bool) -> None:
    model = tiny_lovmm(se3=se3)
    pick_obs = random_observation(seed=1)
    place_obs = random_observation(seed=2) if cross_workspace else None
    out = model.act(pick_obs, place_obs, "put the red block in the blue bowl")
    place_ref = place_obs or pick_obs
    k, (h, w) = TINY_MODEL["n_rotations"], TINY_SHAPE
    for key, obs in (("pick", pick_obs), ("place", place_ref)):
        pose = out[f"{key}_pose"]
        assert pose.shape == (7,) and np.isfinite(pose).all()
        b = obs.bounds
        assert b[0, 0] <= pose[0] <= b[0, 1] and b[1, 0] <= pose[1] <= b[1, 1] and b[2, 0] <= pose[2] <= b[2, 1]
        assert abs(np.linalg.norm(pose[3:]) - 1) < 1e-6
        r, c = out[f"{key}_px"]
        assert 0 <= r < h and 0 <= c < w
        assert geometry.xyz_to_pixel(pose[:3], b) == (r, c)
    assert 0 <= out["place_rot"] < k
    rpy = geometry.euler_from_quat(out["place_pose"][3:])
    assert abs(geometry.wrap_angle(rpy[2] - geometry.bin_to_yaw(out["place_rot"], k))) < 1e-6
    assert out["pick_heatmap"].shape == (h, w) and out["pick_heatmap"].dtype == np.float32
    assert out["place_heatmap"].shape == (k, h, w) and out["place_heatmap"].dtype == np.float32
    assert abs(out["pick_heatmap"].sum() - 1) < 1e-3 and abs(out["place_heatmap"].sum() - 1) < 1e-3
    # the argmax of the returned maps is the returned action
    assert np.unravel_index(out["pick_heatmap"].argmax(), (h, w)) == out["pick_px"]
    assert np.unravel_index(out["place_heatmap"].argmax(), (k, h, w)) == (out["place_rot"], *out["place_px"])
    if se3 is None:
        assert out["roll"] == 0.0 and out["pitch"] == 0.0
        # the carried object keeps its pick height above the surface: its bottom lands on the place surface
        z_top = float(place_ref.height[out["place_px"]]) + float(pick_obs.height[out["pick_px"]])
        z_max = float(place_ref.bounds[2, 1] - place_ref.bounds[2, 0])
        assert math.isclose(out["z"], min(z_top, z_max), abs_tol=1e-6)
    assert model.training  # act() restores the mode


@pytest.mark.parametrize("se3", [TINY_SE3, None])
@pytest.mark.parametrize("factor", [1, 5])
def test_act_in_parts_gives_the_numbers_of_one_act(se3, factor: int) -> None:
    """The household agent picks (place=False), drives, then places at that pick (pick_px=):
    the same poses and pixels as one act() on the same images, at any render size."""
    model = tiny_lovmm(se3=se3)
    shape = (TINY_SHAPE[0] * factor, TINY_SHAPE[1] * factor)
    pick_obs, place_obs = random_observation(shape, seed=5), random_observation(shape, seed=6)
    lang = "put the red block in the blue bowl"
    runs = {"pick": 0, "place": 0}
    model.pick.register_forward_hook(lambda *_: runs.__setitem__("pick", runs["pick"] + 1))
    model.place.register_forward_hook(lambda *_: runs.__setitem__("place", runs["place"] + 1))
    for place_ref in (place_obs, None):
        whole = model.act(pick_obs, place_ref, lang)
        before = dict(runs)
        first = model.act(pick_obs, None, lang, place=False)
        assert runs == {"pick": before["pick"] + 1, "place": before["place"]}  # the place networks did not run
        assert first["place_pose"] is None and first["place_heatmap"] is None
        assert first["pick_px"] == whole["pick_px"] and np.array_equal(first["pick_pose"], whole["pick_pose"])
        assert np.array_equal(first["pick_heatmap"], whole["pick_heatmap"])
        second = model.act(pick_obs, place_ref, lang, pick_px=first["pick_px"])
        assert runs == {"pick": before["pick"] + 1, "place": before["place"] + 1}  # f_pick did not run again
        assert second["pick_heatmap"] is None
        for key in ("pick_px", "place_px", "place_rot"):
            assert second[key] == whole[key]
        for key in ("pick_pose", "place_pose"):
            assert np.array_equal(second[key], whole[key])
        assert np.array_equal(second["place_heatmap"], whole["place_heatmap"])
    with pytest.raises(ValueError, match="outside the pick observation"):
        model.act(pick_obs, None, lang, pick_px=(shape[0], 0))


def test_act_rejects_an_image_size_that_is_no_multiple_of_image_shape() -> None:
    model = tiny_lovmm()
    with pytest.raises(ValueError, match=r"^pick observation is 32x32 pixels but the model's image_shape is 64x32"):
        model.act(random_observation(shape=(32, 32)), None, "x")
    with pytest.raises(ValueError, match=r"^place observation is 128x48 pixels"):
        model.act(random_observation(), random_observation(shape=(128, 48)), "x")


def test_training_rejects_wrong_image_size_with_one_line() -> None:
    model = tiny_lovmm()
    with pytest.raises(ValueError) as exc:
        model.training_step(random_batch(1, shape=(32, 16)), 0)
    assert "image_shape" in str(exc.value) and "\n" not in str(exc.value)


def test_unknown_plugin_and_stream_key_fail_clearly() -> None:
    with pytest.raises(RegistryError, match="known encoders"):
        tiny_lovmm(stream={**TINY_STREAM, "spatial": {"name": "no-such-net"}})
    with pytest.raises(ValueError, match="unknown key"):
        tiny_lovmm(stream={**TINY_STREAM, "spatail": {"name": "transporter-resnet"}})
    with pytest.raises(RegistryError, match="unknown argument"):
        tiny_lovmm(stream={**TINY_STREAM, "semantic": {"name": "small-semantic", "widht": 3}})


def _fit_and_save(model: L.LightningModule, path) -> None:
    loader = DataLoader(RandomSamples(4), batch_size=2)
    trainer = L.Trainer(
        max_steps=1, limit_val_batches=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
        enable_model_summary=False, accelerator="cpu", devices=1,
    )
    trainer.fit(model, loader, loader)
    trainer.save_checkpoint(path)


def test_lightning_checkpoint_roundtrip_with_load_agent(tmp_path) -> None:
    model = tiny_lovmm()
    ckpt = tmp_path / "agent.ckpt"
    _fit_and_save(model, ckpt)
    agent = load_agent(ckpt)
    assert isinstance(agent, LOVMMModule) and not agent.training
    obs = random_observation(seed=3)
    a, b = model.act(obs, None, "stack the cups"), agent.act(obs, None, "stack the cups")
    assert a["pick_px"] == b["pick_px"] and a["place_px"] == b["place_px"] and a["place_rot"] == b["place_rot"]
    assert np.allclose(a["place_heatmap"], b["place_heatmap"], atol=1e-6)


def test_checkpoint_of_another_architecture_fails_with_one_line(tmp_path) -> None:
    ckpt = tmp_path / "agent.ckpt"
    _fit_and_save(tiny_lovmm(), ckpt)
    other = tiny_lovmm(stream=TINY_IMAGE_ONLY, se3=None)
    with pytest.raises(CheckpointMismatchError) as exc:
        other.on_load_checkpoint(torch.load(ckpt, weights_only=True))
    msg = str(exc.value)
    assert "another architecture" in msg and "\n" not in msg and "'" in msg
    # through Lightning's own resume path the same error surfaces
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu", devices=1)
    with pytest.raises(CheckpointMismatchError):
        trainer.fit(other, DataLoader(RandomSamples(2), batch_size=2), ckpt_path=str(ckpt))
    # a PickModule checkpoint is not an agent
    pick_ckpt = tmp_path / "pick.ckpt"
    _fit_and_save(PickModule(TINY_STREAM, image_shape=TINY_SHAPE), pick_ckpt)
    with pytest.raises(CheckpointMismatchError, match="not a LOVMMModule checkpoint") as exc:
        load_agent(pick_ckpt)
    assert "\n" not in str(exc.value)
    # a tampered checkpoint: hyper-parameters of one architecture, weights of another
    sd = torch.load(ckpt, weights_only=True)
    sd["hyper_parameters"]["feature_dim"] = 5
    torch.save(sd, tmp_path / "tampered.ckpt")
    with pytest.raises(CheckpointMismatchError, match="transport.project_query"):
        load_agent(tmp_path / "tampered.ckpt")
    with pytest.raises(FileNotFoundError):
        load_agent(tmp_path / "missing.ckpt")


def test_frozen_clip_trunk_is_shared_and_run_once_per_image(tmp_path) -> None:
    """f_pick, ψ and φ share one frozen trunk of equal weights, run once per distinct image."""
    import open_clip
    from safetensors.torch import save_file

    sd = {k: v.contiguous() for k, v in open_clip.create_model("RN50").state_dict().items() if k.startswith("visual.")}
    save_file(sd, str(tmp_path / "rn50_visual.safetensors"))
    stream = {
        "spatial": {"name": "transporter-resnet", "widths": [8, 8, 16, 16]},
        "semantic": {"name": "clip-rn50", "pretrained": str(tmp_path / "rn50_visual.safetensors"),
                     "decoder_widths": [16, 16, 8, 8, 8, 8]},
        "text": {"name": "hashed-bow", "dim": 8},
    }
    model = LOVMMModule(stream, n_rotations=4, crop_size=8, image_shape=(64, 32))
    trunks = {id(s.semantic.trunk) for s in (model.pick.stream, model.place.query, model.place.key)}
    assert len(trunks) == 1
    calls = []
    model.pick.stream.semantic.trunk.layer1.register_forward_hook(lambda *a: calls.append(1))
    batch = random_batch(2, shape=(64, 32))
    model.training_step(batch, 0)
    assert len(calls) == 2  # the pick image (f_pick and ψ) and the place image (φ)
    calls.clear()
    model.training_step({**batch, "place_img": batch["pick_img"].clone()}, 0)
    assert len(calls) == 1  # one workspace: equal pixels are recognised, the trunk runs once


def test_act_in_bf16_autocast_returns_valid_poses() -> None:
    model = tiny_lovmm()
    model.act_precision = "bf16-mixed"
    out = model.act(random_observation(seed=4), None, "stack the cups")
    assert np.isfinite(out["place_pose"]).all() and 0 <= out["place_rot"] < TINY_MODEL["n_rotations"]
    assert out["place_heatmap"].dtype == np.float32 and abs(out["place_heatmap"].sum() - 1) < 1e-2
    model.act_precision = "fp8"
    with pytest.raises(ValueError, match="act_precision"):
        model.act(random_observation(seed=4), None, "stack the cups")


def _fit_weights(step_in_backward: bool, min_params: int = 0, **trainer_kw) -> tuple[dict, list]:
    torch.manual_seed(0)
    model = tiny_lovmm()
    model.step_in_backward = step_in_backward
    model.step_in_backward_min_params = min_params
    seen: list = []

    class Probe(L.Callback):
        def on_train_batch_end(self, trainer, pl_module, *args) -> None:
            seen.append(pl_module._step_hooks is not None)

    trainer = L.Trainer(max_steps=3, limit_val_batches=0, logger=False, enable_checkpointing=False,
                        enable_progress_bar=False, enable_model_summary=False, accelerator="cpu", devices=1,
                        callbacks=[Probe()], **trainer_kw)
    trainer.fit(model, DataLoader(RandomSamples(6), batch_size=2))
    return {k: v.clone() for k, v in model.state_dict().items()}, seen


def test_fit_steps_adam_inside_backward_to_the_same_weights() -> None:
    fused, seen = _fit_weights(True)
    plain, seen_plain = _fit_weights(False)
    assert seen == [True] * 3 and seen_plain == [False] * 3
    assert all(torch.equal(fused[k], plain[k]) for k in plain)
    # gradient accumulation needs every gradient: then Adam steps after the backward pass
    _, seen_acc = _fit_weights(True, accumulate_grad_batches=2)
    assert not any(seen_acc)
    # a small model steps after the backward pass (the hooks cost more than they save): the same weights
    small, seen_small = _fit_weights(True, min_params=10**9)
    assert not any(seen_small) and all(torch.equal(small[k], plain[k]) for k in plain)


def test_precision_auto_follows_the_cpu(monkeypatch) -> None:
    from lovmm.models import precision as prec

    model = tiny_lovmm(precision="auto")
    assert model.hparams.precision == "auto" and model.act_precision == "auto"
    seen = []
    real = model.predict_batch

    def probe(*args, **kw):
        seen.append(torch.is_autocast_enabled("cpu") and torch.get_autocast_dtype("cpu") == torch.bfloat16)
        return real(*args, **kw)

    monkeypatch.setattr(model, "predict_batch", probe)
    for amx, bf16 in ((True, True), (False, False)):
        monkeypatch.setattr(prec, "measured_cpu_precision", lambda amx=amx: ("bf16-mixed" if amx else "32", {}))
        model.__dict__.pop("_resolved_act_precision", None)
        model.act(random_observation(seed=5), None, "stack the cups")
        assert seen[-1] is bf16
    assert prec.resolve_precision("auto", "cuda") == "32"
    with pytest.raises(ValueError, match="model precision must be one of '32', 'bf16-mixed', 'auto'"):
        tiny_lovmm(precision="fp16")
    assert tiny_lovmm().act_precision == "32"  # the default (tiny.yaml) computes in float32
