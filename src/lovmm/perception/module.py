"""``PixelEmbedderModule``: the LightningModule that trains the pixel embedder the LSeg way.

The frozen text encoder (MiniLM; the CLIP text tower where real weights exist) embeds the
vocabulary's names once; ``text_basis`` (an orthonormal basis of their span) is the feature space.
Per pixel, logits = feature . label embedding / ``temperature`` over the labels that occur in the
training frames, and the loss is cross-entropy against the generic segmentation label (weighted
by ``count ** -class_balance``, so floor and walls do not drown the furniture). A category the
DataModule withholds has no labelled pixel, so it is no training label: it never gets a logit. Only the image
network trains. ``lovmm fit --config configs/perception/lseg_tiny.yaml`` trains it;
``lovmm map export-embedder`` turns its checkpoint into the safetensors file the ``lseg-tiny``
map embedder reads.
"""

from __future__ import annotations

import math
from typing import Any

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F

from lovmm.mapping.text import DEFAULT_TEXT_ENCODER, encode_texts
from lovmm.mapping.vocabulary import load_vocabulary
from lovmm.perception.model import PixelEmbedderNet, text_basis


class PixelEmbedderModule(L.LightningModule):
    """Trains ``PixelEmbedderNet`` against generic segmentation labels (see the module docstring)."""

    def __init__(
        self,
        widths: tuple[int, int, int, int] = (24, 48, 64, 96),
        temperature: float = 0.07,
        lr: float = 3e-3,
        weight_decay: float = 1e-4,
        warmup_steps: int = 50,
        class_balance: float = 0.5,
        text_encoder: str = DEFAULT_TEXT_ENCODER,
        vocabulary: str | None = None,
    ) -> None:
        super().__init__()
        if not temperature > 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        if not 0.0 <= class_balance <= 1.0:
            raise ValueError(f"class_balance is an exponent in [0, 1], got {class_balance}")
        self.save_hyperparameters()
        self.vocabulary = load_vocabulary(vocabulary)
        self.label_names = self.vocabulary.names
        text = encode_texts(self.label_names, text_encoder)  # (L, text_dim), frozen
        basis = text_basis(text)
        self.net = PixelEmbedderNet(basis.shape[1], tuple(widths), text.shape[1])
        with torch.no_grad():
            self.net.text_basis.copy_(torch.from_numpy(basis))
        self.register_buffer("label_text", torch.from_numpy(text @ basis).float())  # (L, dim), unit rows
        self.register_buffer("class_weight", torch.ones(len(self.label_names)))
        self.register_buffer("class_present", torch.ones(len(self.label_names), dtype=torch.bool))
        self._confusion: torch.Tensor | None = None

    # -- set-up from the data -------------------------------------------------------------
    def setup(self, stage: str | None = None) -> None:
        """Weights and the label set from the DataModule's pixel counts (labels never seen get no loss)."""
        dm = getattr(self.trainer, "datamodule", None) if self._trainer is not None else None
        counts = getattr(dm, "label_counts", None) if dm is not None else None
        if counts is None:
            return
        names = getattr(dm, "label_names", self.label_names)
        if list(names) != list(self.label_names):
            raise ValueError("the DataModule's labels are not this model's vocabulary; give both the same vocabulary file")
        counts = torch.as_tensor(np.asarray(counts), dtype=torch.float64)
        self.withheld = tuple(getattr(dm, "withheld", ()) or ())
        leaked = [w for w in self.withheld if counts[self.label_names.index(w)] > 0]
        if leaked:  # the data must never label a withheld category (their pixels are ignored)
            raise ValueError(f"withheld categories {', '.join(leaked)} have labelled pixels in the training frames")
        present = counts > 0
        weight = torch.zeros_like(counts)
        weight[present] = (counts[present] / counts[present].sum()) ** -self.hparams.class_balance
        weight[present] /= weight[present].mean()
        self.class_present.copy_(present)
        self.class_weight.copy_(weight.float())

    # -- the LSeg loss ----------------------------------------------------------------------
    def logits(self, x: torch.Tensor, size: tuple[int, int] | None = None) -> torch.Tensor:
        """(B, L, H, W) per-pixel logits over the vocabulary (labels absent from training masked out)."""
        feat = self.net(x)
        out = torch.einsum("bchw,lc->blhw", feat, self.label_text) / self.hparams.temperature
        out = out.masked_fill(~self.class_present.view(1, -1, 1, 1), -1e4)
        return F.interpolate(out, size=size or x.shape[-2:], mode="bilinear", align_corners=False)

    def _loss(self, batch: tuple[torch.Tensor, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        x, y = batch
        logits = self.logits(x, y.shape[-2:])
        loss = F.cross_entropy(logits, y, weight=self.class_weight, ignore_index=-1)
        return loss, logits.argmax(1), y

    def training_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss, pred, y = self._loss(batch)
        valid = y >= 0
        self.log("train/loss", loss, prog_bar=True)
        self.log("train/acc", (pred[valid] == y[valid]).float().mean() if valid.any() else loss.new_zeros(()))
        return loss

    def on_validation_epoch_start(self) -> None:
        n = len(self.label_names)
        self._confusion = torch.zeros(n, n, dtype=torch.int64, device=self.device)

    def validation_step(self, batch: tuple[torch.Tensor, torch.Tensor], batch_idx: int) -> torch.Tensor:
        loss, pred, y = self._loss(batch)
        self.log("val/loss", loss, prog_bar=True)
        valid = y >= 0
        n = len(self.label_names)
        self._confusion += torch.bincount(y[valid] * n + pred[valid], minlength=n * n).view(n, n)
        return loss

    def on_validation_epoch_end(self) -> None:
        if self._confusion is None or not self._confusion.sum():
            return
        stats = confusion_stats(self._confusion.cpu().numpy())
        self.log("val/acc", stats["pixel_accuracy"])
        self.log("val/miou", stats["miou"])

    # -- optimisation -------------------------------------------------------------------------
    def configure_optimizers(self) -> Any:
        opt = torch.optim.AdamW(self.net.parameters(), lr=self.hparams.lr, weight_decay=self.hparams.weight_decay)
        total = max(1, int(self.trainer.estimated_stepping_batches)) if self._trainer is not None else 1000
        warm = max(1, min(self.hparams.warmup_steps, total // 4))

        def factor(step: int) -> float:
            if step < warm:
                return (step + 1) / warm
            return 0.5 * (1 + math.cos(math.pi * min(1.0, (step - warm) / max(1, total - warm)))) * 0.98 + 0.02

        return {"optimizer": opt, "lr_scheduler": {"scheduler": torch.optim.lr_scheduler.LambdaLR(opt, factor),
                                                   "interval": "step"}}

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["lovmm_labels"] = list(self.label_names)
        checkpoint["lovmm_trained_labels"] = [n for n, p in zip(self.label_names, self.class_present.tolist()) if p]
        checkpoint["lovmm_withheld_labels"] = list(getattr(self, "withheld", ()))


def confusion_stats(confusion: np.ndarray, names: list[str] | None = None) -> dict[str, Any]:
    """Pixel accuracy, mean IoU over the classes that occur (as truth or prediction), per-class IoU."""
    c = np.asarray(confusion, dtype=np.float64)
    tp = np.diag(c)
    truth, pred = c.sum(1), c.sum(0)
    union = truth + pred - tp
    occurs = truth > 0
    iou = np.where(union > 0, tp / np.maximum(union, 1), np.nan)
    out: dict[str, Any] = {
        "pixel_accuracy": float(tp.sum() / max(c.sum(), 1)),
        "miou": float(np.nanmean(iou[occurs])) if occurs.any() else float("nan"),
    }
    if names is not None:
        out["iou"] = {n: round(float(iou[i]), 4) for i, n in enumerate(names) if occurs[i]}
        out["pixels"] = {n: int(truth[i]) for i, n in enumerate(names) if occurs[i]}
    return out
