"""The learned map embedders ``lseg-tiny`` and ``lseg-tiny-withheld`` (``MAP_EMBEDDERS`` plugins).

They live with the network they run (``lovmm.perception.model``) and its weights
(``lovmm.perception.weights``), above the map package whose ``PixelEmbedder`` they implement; the
registry imports this module on its first ``MAP_EMBEDDERS`` lookup (``lovmm.registry``). See
``lovmm.mapping.embedders`` for the embedders' contract and the other plugins.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from lovmm.mapping.camera import Frame
from lovmm.mapping.embedders import PixelEmbedder, PixelEmbedding
from lovmm.mapping.text import DEFAULT_TEXT_ENCODER, encode_texts
from lovmm.registry import MAP_EMBEDDERS


def _fuse_batchnorm(net: Any) -> Any:
    """A copy of ``net`` (eval mode) whose conv + BatchNorm pairs are one convolution (same outputs)."""
    import copy

    from torch import nn
    from torch.nn.utils.fusion import fuse_conv_bn_eval

    fast = copy.deepcopy(net).eval()
    for module in fast.modules():
        if isinstance(module, nn.Sequential):
            for i in range(len(module) - 1):
                if isinstance(module[i], nn.Conv2d) and isinstance(module[i + 1], nn.BatchNorm2d):
                    module[i] = fuse_conv_bn_eval(module[i], module[i + 1])
                    module[i + 1] = nn.Identity()
    return fast


@MAP_EMBEDDERS.register("lseg-tiny")
class LSegTinyEmbedder(PixelEmbedder):
    """The learned open-vocabulary pixel embedder (``lovmm.perception``), from its weights file."""

    name = "lseg-tiny"  # the registry name; its shipped weights are the default

    def __init__(self, weights: str | None = None) -> None:
        from lovmm.perception.weights import file_digest, load_weights, shipped_weights

        self.weights = weights
        self.net, self.weights_info = load_weights(weights if weights is not None else shipped_weights(self.name))
        self._fast = _fuse_batchnorm(self.net)  # inference copy: each BatchNorm folded into its convolution
        self.digest = file_digest(self.weights_info["path"])
        self.text_encoder = str(self.weights_info.get("text_encoder", DEFAULT_TEXT_ENCODER))
        self.dim = int(self.weights_info["dim"])
        self._basis = self.net.text_basis.detach().cpu().numpy()

    def embed(self, frame: Frame) -> PixelEmbedding:
        """(H, W, dim) unit features of the frame (colour, depth and camera pose; no segmentation)."""
        import torch
        import torch.nn.functional as F

        from lovmm.perception.model import frame_inputs

        x = frame_inputs(frame.rgb, frame.depth, frame.pose, frame.camera.intrinsics)
        with torch.no_grad():
            feat = self._fast(torch.from_numpy(x)[None])
            feat = F.interpolate(feat, size=frame.depth.shape, mode="bilinear", align_corners=False)
            feat = F.normalize(feat, dim=1)[0].permute(1, 2, 0)
        return PixelEmbedding(dense=feat.numpy())

    def embed_text(self, texts: Sequence[str]) -> np.ndarray:
        """Text embeddings projected into the feature space (norm <= 1: the part in the vocabulary's span)."""
        if not len(texts):
            return np.zeros((0, self.dim), dtype=np.float32)
        return (encode_texts(list(texts), self.text_encoder) @ self._basis).astype(np.float32)

    def spec(self) -> dict[str, Any]:
        return {"name": self.name, "weights": self.weights}

    def info(self) -> dict[str, Any]:
        w = self.weights_info
        out = {"oracle": False, "weights": w["path"], "sha256": self.digest, "trained_on": w.get("trained_on"),
               "command": w.get("command"), "steps": w.get("steps"), "trained_labels": w.get("trained_labels")}
        if w.get("withheld_labels"):
            out["withheld_labels"] = list(w["withheld_labels"])
        return out


@MAP_EMBEDDERS.register("lseg-tiny-withheld")
class LSegTinyWithheldEmbedder(LSegTinyEmbedder):
    """lseg-tiny trained with the unseen scenes' own fixtures and containers withheld from its labels
    (their pixels ignored, no extra furniture of them): an open-vocabulary test of the same network."""

    name = "lseg-tiny-withheld"
