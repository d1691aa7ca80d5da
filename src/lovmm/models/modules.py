"""LightningModules: the pick, place and SE(3) learners and the LOVMM agent that combines them.

Final constructor of the agent (configs give plain dicts for the plugin specs)::

    LOVMMModule(
        stream: dict,                         # stream spec, see lovmm.models.streams
        crop: dict | None = None,             # {"name": "feature"} (LOVMM) or {"name": "input"}
        n_rotations: int = 36,                # k yaw bins
        crop_size: int = 64,                  # c
        feature_dim: int = 3,                 # d
        se3: dict | None = None,              # None: 3-DoF; {} or {"channels": 24, ...}: SE(3) heads
        image_shape: tuple[int, int] = (320, 160),
        lr: float = 1e-4,
        correlation: str = "fft",             # "fft" or "conv" (grouped conv)
        precision: str = "32",                # "32", "bf16-mixed" or "auto" (act and lovmm fit)
    )

``PickModule(stream, image_shape, lr)``, ``PlaceModule(stream, crop, n_rotations, crop_size,
feature_dim, image_shape, lr, correlation)`` and ``SE3Module(stream, crop, n_rotations,
crop_size, feature_dim, se3, image_shape, lr, correlation)`` train one head each on the same
batches (``SE3Module`` trains the SE(3) regression alone, reading the correlations at the
expert's place). ``LOVMMModule`` holds the same networks (``pick``: f_pick, ``place``: ψ, φ and
the heads) and trains them jointly: total loss = pick CE + place CE (+ roll, pitch, z Huber).

Batches are the sample dicts of :mod:`lovmm.data.episode` stacked by the default collate. Logged:
``train/loss`` and ``train/loss_{pick,place,roll,pitch,z}``; in validation/test ``val/loss``
(the checkpoint monitor), ``val/pick_px_err``, ``val/place_px_err`` (pixels, place scored at
the expert's pick), ``val/yaw_err_deg``, ``val/{roll,pitch}_err_deg`` and ``val/z_err_m``
(SE(3) read at the expert's place).
"""

from __future__ import annotations

import contextlib
import logging
import math
from collections.abc import Mapping
from typing import Any

import lightning as L
import numpy as np
import torch
from torch import nn
from torchmetrics import MeanMetric

from lovmm import geometry
from lovmm.data.resolution import block_factor, pixel_to_full, pose_to_full_frame, reduce_observation
from lovmm.models.checkpoints import CheckpointMismatchError, leave_out_frozen, restore_frozen
from lovmm.models.optim import adam, step_in_backward, step_in_backward_allowed
from lovmm.models.precision import check_precision, resolve_precision
from lovmm.models.preprocess import check_image
from lovmm.models.streams import (
    PickNet,
    PlaceNet,
    build_text_encoder,
    check_stream_spec,
    deepcopy_spec,
    share_frozen_trunks,
    unravel_pick,
    unravel_place,
)

log = logging.getLogger(__name__)


def yaw_to_bin(yaw: torch.Tensor, n_rotations: int) -> torch.Tensor:
    """Nearest yaw bin (long) of yaws in radians, as :func:`lovmm.geometry.yaw_to_bin`."""
    step = 2 * math.pi / n_rotations
    return torch.round(torch.remainder(yaw.double(), 2 * math.pi) / step).long() % n_rotations


def angle_error(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Absolute circular difference of two angles in radians, in [0, pi]."""
    d = torch.remainder(a - b + math.pi, 2 * math.pi) - math.pi
    return d.abs()


def compare_state_dicts(
    own: Mapping[str, torch.Tensor],
    other: Mapping[str, torch.Tensor],
    source: str,
    hint: str = "use the config it was trained with (lovmm.models.load_agent rebuilds it from the checkpoint)",
) -> None:
    """Raise one CheckpointMismatchError line naming the first difference of keys or shapes."""
    missing = [k for k in own if k not in other]
    unexpected = [k for k in other if k not in own]
    shapes = [k for k in own if k in other and tuple(own[k].shape) != tuple(other[k].shape)]
    if not (missing or unexpected or shapes):
        return
    parts = []
    if missing:
        parts.append(f"{len(missing)} weight(s) the model needs are absent (e.g. '{missing[0]}')")
    if unexpected:
        parts.append(f"{len(unexpected)} weight(s) the model lacks (e.g. '{unexpected[0]}')")
    if shapes:
        k = shapes[0]
        parts.append(f"'{k}' is {tuple(other[k].shape)} there but {tuple(own[k].shape)} here")
    raise CheckpointMismatchError(
        f"{source} is a checkpoint of another architecture: {'; '.join(parts)}; {hint}"
    )


def same_workspace_images(batch: Mapping[str, Any]) -> Mapping[str, Any]:
    """Let place_img be the pick_img tensor itself when both hold the same pixels (one workspace),
    so features of frozen trunks are computed once for both."""
    pick, place = batch.get("pick_img"), batch.get("place_img")
    if pick is None or place is None or pick is place or pick.shape != place.shape or not torch.equal(pick, place):
        return batch
    return {**batch, "place_img": pick}


def _check_batch(batch: Mapping[str, Any], keys: tuple[str, ...], image_shape: tuple[int, int]) -> None:
    missing = [k for k in keys if k not in batch]
    if missing == ["place_fine"]:
        raise KeyError(
            "batch lacks place_fine, the finer place image this model's SE(3) head reads (model.se3.fine_shape); "
            "train it on DemoDataModule with place_fine_shape set (the demo data configs take it from the model)"
        )
    if missing:
        raise KeyError(f"batch lacks {', '.join(missing)}; a batch is the sample dict of lovmm.data.episode")
    for k in ("pick_img", "place_img"):
        if k in batch:
            check_image(batch[k], k)
            if tuple(batch[k].shape[-2:]) != tuple(image_shape):
                raise ValueError(
                    f"{k} is {tuple(batch[k].shape[-2:])} pixels but the model was built for image_shape "
                    f"{tuple(image_shape)}; set image_shape in the model config to the data's size"
                )


class _ManipulationModule(L.LightningModule):
    """Shared machinery: text encoder, Adam, metrics, checkpoint compatibility."""

    image_shape: tuple[int, int]
    lr: float

    def _setup_common(self, stream: Mapping[str, Any], image_shape: tuple[int, int], lr: float) -> dict[str, Any]:
        stream = check_stream_spec(deepcopy_spec(stream))
        self.text = build_text_encoder(stream)
        self.image_shape = (int(image_shape[0]), int(image_shape[1]))
        self.lr = float(lr)
        self.metrics = nn.ModuleDict()
        return stream

    def _add_metrics(self, names: tuple[str, ...]) -> None:
        for stage in ("val", "test"):
            for n in names:
                self.metrics[f"{stage}_{n}"] = MeanMetric()

    def _log_metric(self, stage: str, name: str, values: torch.Tensor) -> None:
        metric = self.metrics[f"{stage}_{name}"]
        metric.update(values.detach().float())
        self.log(f"{stage}/{name}", metric, on_step=False, on_epoch=True, batch_size=values.numel())

    def _finish_setup(self) -> None:
        # Weights stay in the default (contiguous) format. Converting them to channels_last like
        # the activations saves oneDNN a reorder per convolution call, but with channels_last
        # weights a real `lovmm fit` of the tiny config at 320 x 160 corrupted the heap (glibc:
        # "free(): invalid next size", torch 2.14.1, CPU; float32 and bf16 alike), and the same
        # fit with contiguous weights ran clean (tests/data/test_sim_demos.py catches it).
        return

    def configure_optimizers(self) -> torch.optim.Optimizer:
        """Adam (CLIPort's, lr ``self.lr``), the fused kernel on CPU/CUDA (:func:`lovmm.models.optim.adam`)."""
        params = [p for p in self.parameters() if p.requires_grad]
        return adam(params, self.lr)

    #: update each weight as soon as its gradient is complete (lovmm.models.optim) where the
    #: trainer allows it: same weights, 4 bytes per trained parameter less at the peak
    step_in_backward: bool = True
    #: ... for models with at least this many trained parameters: below it the memory saved is a
    #: few MB, and the per-parameter hooks (one fused Adam call per tensor) cost more time than one
    #: fused step over all of them after the backward pass (tiny config: ~28 ms of a 330 ms step)
    step_in_backward_min_params: int = 20_000_000

    _step_hooks = None

    def install_step_in_backward(self, optimizer: torch.optim.Optimizer):
        """Step ``optimizer`` inside the backward pass (what ``lovmm fit`` does in one process)."""
        self._step_hooks = step_in_backward(optimizer)
        return self._step_hooks

    def on_fit_start(self) -> None:
        self._step_hooks = None
        if not self.step_in_backward or not self.automatic_optimization:
            return
        why_not = step_in_backward_allowed(self.trainer)
        trained = sum(p.numel() for p in self.parameters() if p.requires_grad)
        if why_not is None and trained < self.step_in_backward_min_params:
            why_not = (f"{trained / 1e6:.1f} M trained parameters (< {self.step_in_backward_min_params / 1e6:g} M: "
                       "one fused step after the backward pass is faster, and the memory the hooks save is small)")
        if why_not is not None:
            log.info("Adam steps after the backward pass: %s", why_not)
            return
        opts = self.trainer.optimizers
        if len(opts) == 1:
            self.install_step_in_backward(opts[0])
            log.info("Adam updates each weight inside the backward pass (gradients are not kept)")

    def on_fit_end(self) -> None:
        hooks = getattr(self, "_step_hooks", None)
        if hooks is not None:
            hooks.remove()
            self._step_hooks = None

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["lovmm_module"] = type(self).__name__  # which module rebuilds it (load_agent)
        leave_out_frozen(self, checkpoint)  # the installed text encoder's weights: recorded by source and sha256

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        restore_frozen(self, checkpoint, "this checkpoint")
        sd = checkpoint.get("state_dict")
        if isinstance(sd, Mapping):
            compare_state_dicts(self.state_dict(), sd, "this checkpoint")

    def validation_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        return self._evaluate(batch, "val")

    def test_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        return self._evaluate(batch, "test")

    def _evaluate(self, batch: Mapping[str, Any], stage: str) -> torch.Tensor:
        raise NotImplementedError

    # --- shared pieces of the pick / place / SE(3) steps ------------------------------
    def _pick_losses(self, batch, lang, cache, stage: str | None) -> dict[str, torch.Tensor]:
        logits = self.pick(batch["pick_img"], lang, cache)
        loss = self.pick.head.loss(logits, batch["pick_px"])
        if stage is not None:
            err = (unravel_pick(logits) - batch["pick_px"]).float().norm(dim=1)
            self._log_metric(stage, "pick_px_err", err)
        return {"pick": loss}

    def _place_losses(
        self, batch, lang, cache, stage: str | None, transport: bool = True, se3: bool = True
    ) -> dict[str, torch.Tensor]:
        k = self.place.n_rotations
        place_bin = yaw_to_bin(batch["place_yaw"], k)
        out = self.place(
            batch["pick_img"], batch["place_img"], lang, batch["pick_px"], batch["place_px"], place_bin, cache,
            place_fine=batch.get("place_fine"),
        )
        losses: dict[str, torch.Tensor] = {}
        if transport:
            logits = out["place_logits"]
            losses["place"] = self.place.transport.loss(logits, batch["place_px"], place_bin)
            if stage is not None:
                rot, px = unravel_place(logits)
                self._log_metric(stage, "place_px_err", (px - batch["place_px"]).float().norm(dim=1))
                yaw = rot.double() * (2 * math.pi / k)
                self._log_metric(stage, "yaw_err_deg", torch.rad2deg(angle_error(yaw, batch["place_yaw"].double())))
        if se3 and self.place.se3 is not None:
            # roll and pitch as act() uses them, composed with the bin's yaw (not the exact one): the
            # tool axis then points where the demonstration's did (geometry.tilt_at_yaw)
            roll, pitch = geometry.tilt_at_yaw(
                batch["place_roll"].double(), batch["place_pitch"].double(), batch["place_yaw"].double(),
                place_bin.double() * (2 * math.pi / k), xp=torch,
            )
            target = torch.stack([roll, pitch, batch["place_z"].double()], dim=1).float()
            pred = out["se3"]
            losses.update(self.place.se3.loss(pred, target))
            if stage is not None:
                self._log_metric(stage, "roll_err_deg", torch.rad2deg(angle_error(pred[:, 0], target[:, 0])))
                self._log_metric(stage, "pitch_err_deg", torch.rad2deg(angle_error(pred[:, 1], target[:, 1])))
                self._log_metric(stage, "z_err_m", (pred[:, 2] - target[:, 2]).abs())
        return losses

    def _log_losses(self, stage: str, losses: dict[str, torch.Tensor], batch_size: int) -> torch.Tensor:
        total = torch.stack(list(losses.values())).sum()
        on_step = stage == "train"
        for name, value in losses.items():
            self.log(f"{stage}/loss_{name}", value, on_step=on_step, on_epoch=True, batch_size=batch_size)
        self.log(f"{stage}/loss", total, on_step=on_step, on_epoch=True, prog_bar=True, batch_size=batch_size)
        return total


class PickModule(_ManipulationModule):
    """Trains f_pick (two-stream FCN + attention head) with cross-entropy over pixels."""

    def __init__(self, stream: dict, image_shape: tuple[int, int] = (320, 160), lr: float = 1e-4) -> None:
        super().__init__()
        self.save_hyperparameters()
        stream = self._setup_common(stream, image_shape, lr)
        self.pick = PickNet(stream, self.text.dim)
        share_frozen_trunks([self.pick.stream], [stream])
        self._add_metrics(("pick_px_err",))
        self._finish_setup()

    def forward(self, image: torch.Tensor, lang: list[str]) -> torch.Tensor:
        """Pick logits (B, H, W) of (B, 4, H, W) images and their instructions."""
        return self.pick(image, self.text(lang))

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        _check_batch(batch, ("pick_img", "pick_px", "lang"), self.image_shape)
        losses = self._pick_losses(batch, self.text(batch["lang"]), {}, None)
        return self._log_losses("train", losses, len(batch["lang"]))

    def _evaluate(self, batch: Mapping[str, Any], stage: str) -> torch.Tensor:
        _check_batch(batch, ("pick_img", "pick_px", "lang"), self.image_shape)
        losses = self._pick_losses(batch, self.text(batch["lang"]), {}, stage)
        return self._log_losses(stage, losses, len(batch["lang"]))


class PlaceModule(_ManipulationModule):
    """Trains ψ and φ with the transport head: cross-entropy over place pixels x k rotations."""

    def __init__(
        self,
        stream: dict,
        crop: dict | None = None,
        n_rotations: int = 36,
        crop_size: int = 64,
        feature_dim: int = 3,
        image_shape: tuple[int, int] = (320, 160),
        lr: float = 1e-4,
        correlation: str = "fft",
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        stream = self._setup_common(stream, image_shape, lr)
        self.place = PlaceNet(
            stream, self.text.dim, crop or {"name": "feature"}, n_rotations, crop_size, feature_dim, correlation, None
        )
        share_frozen_trunks([self.place.query, self.place.key], [stream, stream])
        self._add_metrics(("place_px_err", "yaw_err_deg"))
        self._finish_setup()

    _keys = ("pick_img", "place_img", "pick_px", "place_px", "place_yaw", "lang")

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        _check_batch(batch, self._keys, self.image_shape)
        losses = self._place_losses(batch, self.text(batch["lang"]), {}, None)
        return self._log_losses("train", losses, len(batch["lang"]))

    def _evaluate(self, batch: Mapping[str, Any], stage: str) -> torch.Tensor:
        _check_batch(batch, self._keys, self.image_shape)
        losses = self._place_losses(batch, self.text(batch["lang"]), {}, stage)
        return self._log_losses(stage, losses, len(batch["lang"]))


class SE3Module(_ManipulationModule):
    """Trains ψ', φ' and the roll / pitch / z MLPs (Huber) at the expert's place (u, v, θ)."""

    def __init__(
        self,
        stream: dict,
        crop: dict | None = None,
        n_rotations: int = 36,
        crop_size: int = 64,
        feature_dim: int = 3,
        se3: dict | None = None,
        image_shape: tuple[int, int] = (320, 160),
        lr: float = 1e-4,
        correlation: str = "fft",
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        stream = self._setup_common(stream, image_shape, lr)
        self.place = PlaceNet(
            stream, self.text.dim, crop or {"name": "feature"}, n_rotations, crop_size, feature_dim, correlation,
            dict(se3 or {}),
        )
        share_frozen_trunks([self.place.query, self.place.key], [stream, stream])
        self._add_metrics(("roll_err_deg", "pitch_err_deg", "z_err_m"))
        self._finish_setup()

    _keys = ("pick_img", "place_img", "pick_px", "place_px", "place_yaw", "place_roll", "place_pitch", "place_z", "lang")

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        _check_batch(batch, self._keys, self.image_shape)
        losses = self._place_losses(batch, self.text(batch["lang"]), {}, None, transport=False)
        return self._log_losses("train", losses, len(batch["lang"]))

    def _evaluate(self, batch: Mapping[str, Any], stage: str) -> torch.Tensor:
        _check_batch(batch, self._keys, self.image_shape)
        losses = self._place_losses(batch, self.text(batch["lang"]), {}, stage, transport=False)
        return self._log_losses(stage, losses, len(batch["lang"]))


class LOVMMModule(_ManipulationModule):
    """The LOVMM agent: f_pick, ψ, φ (+ SE(3) heads) trained jointly; ``act`` gives SE(3) poses.

    ``precision``: ``"32"``, ``"bf16-mixed"`` or ``"auto"`` (:mod:`lovmm.models.precision`: bf16
    on CPUs with AMX-BF16, float32 elsewhere, resolved when it is used and logged). It is what
    act() computes in and what ``lovmm fit`` trains in unless the trainer config sets
    ``trainer.precision`` itself. ``act_precision`` (an attribute, initially ``precision``)
    overrides it for act() alone (``load_agent(..., precision=...)`` sets it).
    """

    def __init__(
        self,
        stream: dict,
        crop: dict | None = None,
        n_rotations: int = 36,
        crop_size: int = 64,
        feature_dim: int = 3,
        se3: dict | None = None,
        image_shape: tuple[int, int] = (320, 160),
        lr: float = 1e-4,
        correlation: str = "fft",
        precision: str = "32",
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        stream = self._setup_common(stream, image_shape, lr)
        self.pick = PickNet(stream, self.text.dim)
        self.place = PlaceNet(
            stream, self.text.dim, crop or {"name": "feature"}, n_rotations, crop_size, feature_dim, correlation,
            None if se3 is None else dict(se3),
        )
        share_frozen_trunks([self.pick.stream, self.place.query, self.place.key], [stream] * 3)
        names = ("pick_px_err", "place_px_err", "yaw_err_deg")
        if self.place.se3 is not None:
            names += ("roll_err_deg", "pitch_err_deg", "z_err_m")
        self._add_metrics(names)
        self.precision = check_precision(precision, "model precision")
        self.act_precision = self.precision
        self._finish_setup()

    @property
    def n_rotations(self) -> int:
        return self.place.n_rotations

    @property
    def place_fine_shape(self) -> tuple[int, int] | None:
        """(rows, cols) of the finer place image the SE(3) head reads (``place_fine``), None if none."""
        return self.place.fine_shape

    def _keys(self) -> tuple[str, ...]:
        keys = ("pick_img", "place_img", "pick_px", "place_px", "place_yaw", "lang")
        if self.place.se3 is not None:
            keys += ("place_roll", "place_pitch", "place_z")
        return keys + (("place_fine",) if self.place.fine_shape is not None else ())

    def _losses(self, batch: Mapping[str, Any], stage: str | None) -> dict[str, torch.Tensor]:
        _check_batch(batch, self._keys(), self.image_shape)
        lang = self.text(batch["lang"])
        cache: dict = {}  # frozen-trunk features shared by f_pick, ψ and φ within this step
        batch = same_workspace_images(batch)
        losses = self._pick_losses(batch, lang, cache, stage)
        losses.update(self._place_losses(batch, lang, cache, stage))
        return losses

    def training_step(self, batch: Mapping[str, Any], batch_idx: int) -> torch.Tensor:
        if self._step_hooks is not None and torch.is_grad_enabled():
            return self._log_losses("train", self._pick_first_losses(batch), len(batch["lang"]))
        return self._log_losses("train", self._losses(batch, None), len(batch["lang"]))

    def _pick_first_losses(self, batch: Mapping[str, Any]) -> dict[str, torch.Tensor]:
        """The losses of a training step whose pick part is back-propagated (and, with the weights
        stepped inside the backward pass, f_pick updated) before the place networks run.

        f_pick's parameters get gradients from the pick loss only and ψ, φ's from the place and
        SE(3) losses only (the text encoder and CLIP trunks are frozen), so this is the same update
        as one backward pass of the sum, while f_pick's activations are freed before ψ and φ make
        theirs. The returned pick loss is detached; the caller back-propagates the rest.
        """
        _check_batch(batch, self._keys(), self.image_shape)
        lang = self.text(batch["lang"])
        cache: dict = {}
        batch = same_workspace_images(batch)
        losses = self._pick_losses(batch, lang, cache, None)
        with torch.autocast(self.device.type, enabled=False):  # backward outside autocast, as Lightning's
            losses["pick"].backward()
        losses["pick"] = losses["pick"].detach()
        losses.update(self._place_losses(batch, lang, cache, None))
        return losses

    def _evaluate(self, batch: Mapping[str, Any], stage: str) -> torch.Tensor:
        return self._log_losses(stage, self._losses(batch, stage), len(batch["lang"]))

    def predict_step(self, batch: Mapping[str, Any], batch_idx: int) -> dict[str, torch.Tensor]:
        """Pick pixel, place pixel, bin and (with SE(3) heads) roll/pitch/z for a batch."""
        out = self.predict_batch(batch["pick_img"], batch["place_img"], list(batch["lang"]))
        return {k: v for k, v in out.items() if not k.endswith("_logits")}

    @torch.no_grad()
    def predict_batch(
        self, pick_img: torch.Tensor, place_img: torch.Tensor, lang: list[str], place_fine: torch.Tensor | None = None,
        pick_px: torch.Tensor | None = None, place: bool = True,
    ) -> dict[str, torch.Tensor]:
        """Argmax pick and place (B,) of (B, 4, H, W) images; logits included. ``place_fine``: the
        place image at ``place_fine_shape`` when the SE(3) head reads one.

        The two halves can run apart, with the same numbers as together: ``place=False`` runs f_pick
        only (no place keys), and ``pick_px`` ((B, 2) pixels of f_pick's argmax from an earlier call
        on the same pick image) runs ψ and φ at it without running f_pick again (``pick_logits`` None).
        """
        check_image(pick_img, "pick image")
        check_image(place_img, "place image")
        emb = self.text(lang)
        cache: dict = {}
        pick_logits = None
        if pick_px is None:
            pick_logits = self.pick(pick_img, emb, cache)
            pick_px = unravel_pick(pick_logits)
        if not place:
            return {"pick_logits": pick_logits, "pick_px": pick_px}
        out = self.place(pick_img, place_img, emb, pick_px, trunk_cache=cache, place_fine=place_fine)
        rot, place_px = unravel_place(out["place_logits"])
        res = {
            "pick_logits": pick_logits,
            "place_logits": out["place_logits"],
            "pick_px": pick_px,
            "place_px": place_px,
            "place_rot": rot,
        }
        if "se3" in out:
            res["se3"] = out["se3"]
        return res

    def _act_precision(self, device_type: str) -> str:
        """``act_precision`` resolved for ``device_type`` ("auto" once per device type, logged)."""
        p = check_precision(getattr(self, "act_precision", "32"), "act_precision")
        if p != "auto":
            return p
        cache = self.__dict__.setdefault("_resolved_act_precision", {})
        if device_type not in cache:
            cache[device_type] = resolve_precision("auto", device_type, "act() precision")
        return cache[device_type]

    # act() takes pick_px= and place= (the household agent picks first and places after driving)
    act_in_parts = True

    @torch.no_grad()
    def act(self, pick_obs, place_obs=None, lang: str = "", *, pick_px: tuple[int, int] | None = None,
            place: bool = True) -> dict[str, Any]:
        """SE(3) pick and place poses for one observation pair (see the agent API in the module docs).

        ``pick_obs``/``place_obs`` are :class:`lovmm.data.episode.Observation`; ``place_obs=None``
        means the pick workspace is also the place workspace. Observations may have any integer
        multiple of ``image_shape`` as their size (the simulator's 320 x 160 for a 64 x 32 model):
        they are block-reduced first (:mod:`lovmm.data.resolution`). Poses are (7,) position +
        quaternion (x, y, z, w) in the frame of the workspace (observation) they refer to;
        ``pick_px``/``place_px`` are pixels of the observations as given (a block's centre), the
        heatmaps are at ``model_image_shape``.

        In parts, with the same numbers as one call: ``place=False`` gives the pick only (the place
        keys are None); ``pick_px`` (the ``pick_px`` an earlier call returned for this ``pick_obs``)
        gives the place at that pick without running the pick network (``pick_heatmap`` None).
        """
        f_pick = block_factor(pick_obs.color.shape[:2], self.image_shape, "pick observation")
        f_place = f_pick if place_obs is None else block_factor(place_obs.color.shape[:2], self.image_shape, "place observation")
        fine_obs = None
        if self.place_fine_shape is not None:
            full = pick_obs if place_obs is None else place_obs
            f_fine = block_factor(full.color.shape[:2], self.place_fine_shape, "place observation (for the SE(3) head)")
            fine_obs = reduce_observation(full, f_fine)
        pick_obs = reduce_observation(pick_obs, f_pick)
        place_obs = pick_obs if place_obs is None else reduce_observation(place_obs, f_place)
        was_training = self.training
        if was_training:  # eval() walks every submodule: only when there is a mode to change
            self.eval()
        try:
            dev = self.device
            dtype = next((p.dtype for p in self.parameters() if p.is_floating_point()), torch.float32)
            pick_img = torch.from_numpy(pick_obs.to_image()).to(dev, dtype)[None]
            place_img = pick_img if place_obs is pick_obs else torch.from_numpy(place_obs.to_image()).to(dev, dtype)[None]
            precision = self._act_precision(dev.type)
            # "32" leaves any autocast the caller opened in force (no nested enabled=False)
            ctx = (
                torch.autocast(dev.type, dtype=torch.bfloat16)
                if precision == "bf16-mixed"
                else contextlib.nullcontext()
            )
            fine_img = None if fine_obs is None else torch.from_numpy(fine_obs.to_image()).to(dev, dtype)[None]
            given = None
            if pick_px is not None:
                r, c = int(pick_px[0]) // f_pick, int(pick_px[1]) // f_pick
                if not (0 <= r < self.image_shape[0] and 0 <= c < self.image_shape[1]):
                    raise ValueError(f"act(pick_px={tuple(pick_px)}) is outside the pick observation "
                                     f"({pick_obs.color.shape[0] * f_pick}x{pick_obs.color.shape[1] * f_pick} pixels)")
                given = torch.tensor([[r, c]], dtype=torch.long, device=dev)
            with ctx:
                kw: dict[str, Any] = {} if fine_img is None else {"place_fine": fine_img}
                if given is not None or not place:  # only then: predict_batch overrides may not take them
                    kw.update(pick_px=given, place=place)
                out = self.predict_batch(pick_img, place_img, [lang], **kw)
        finally:
            if was_training:
                self.train(True)
        k = self.place.n_rotations
        pick_px = tuple(int(v) for v in out["pick_px"][0].tolist())
        pick_heat = None if out["pick_logits"] is None else (
            torch.softmax(out["pick_logits"][0].flatten().float(), 0).view(self.image_shape).cpu().numpy().astype(np.float32))
        pick_xyz = geometry.pixel_to_xyz(pick_px, pick_obs.height, pick_obs.bounds)
        # reduced observations are in the workspace frame scaled by 1/f: back to the given frames
        pick_pose = pose_to_full_frame(np.concatenate([pick_xyz, [0.0, 0.0, 0.0, 1.0]]), f_pick)
        if not place:
            return {"pick_pose": pick_pose, "place_pose": None, "pick_px": pixel_to_full(pick_px, f_pick),
                    "place_px": None, "place_rot": None, "roll": None, "pitch": None, "z": None,
                    "pick_heatmap": pick_heat, "place_heatmap": None, "model_image_shape": self.image_shape}
        place_px = tuple(int(v) for v in out["place_px"][0].tolist())
        rot = int(out["place_rot"][0])
        yaw = geometry.bin_to_yaw(rot, k)
        if "se3" in out:
            roll, pitch, z = (float(v) for v in out["se3"][0].tolist())
        else:
            # SE(2) place: the carried object keeps the height it had at the pick (the suction
            # height above the pick surface), so its bottom lands on the place surface.
            roll, pitch = 0.0, 0.0
            z = float(place_obs.height[place_px]) + float(pick_obs.height[pick_px])
        z = float(np.clip(z, 0.0, float(place_obs.bounds[2, 1] - place_obs.bounds[2, 0])))
        place_xyz = geometry.pixel_to_xyz(place_px, z, place_obs.bounds)
        # reduced observations are in the workspace frame scaled by 1/f: back to the given frames
        place_pose = pose_to_full_frame(np.concatenate([place_xyz, geometry.quat_from_euler(roll, pitch, yaw)]), f_place)
        place_heat = torch.softmax(out["place_logits"][0].flatten().float(), 0).view(k, *self.image_shape)
        return {
            "pick_pose": pick_pose,
            "place_pose": place_pose,
            "pick_px": pixel_to_full(pick_px, f_pick),
            "place_px": pixel_to_full(place_px, f_place),
            "place_rot": rot,
            "roll": roll,
            "pitch": pitch,
            "z": z,
            "pick_heatmap": pick_heat,
            "place_heatmap": place_heat.cpu().numpy().astype(np.float32),
            "model_image_shape": self.image_shape,
        }
