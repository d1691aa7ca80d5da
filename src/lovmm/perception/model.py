"""The LSeg-style pixel embedder network and its input features.

``frame_inputs`` turns one RGB-D frame with its camera pose into the network's input: colour,
the height of every pixel above the floor (twice: over the room's height, and stretched over the
first ``LOW_HEIGHT`` metres, where a rug or a floor mat differs from the floor) and the upward
component of its surface normal (both from the depth and the camera pose, the way the map builder
back-projects pixels), and a validity mask. ``PixelEmbedderNet`` is a small encoder-decoder (stride 16 at the bottom, lateral skips)
that gives a ``dim``-dimensional unit feature per input pixel at a quarter of the input's
resolution (the input is the frame at half resolution; the embedder upsamples the features to
the frame).

The feature space is the text encoder's, restricted to the span of the vocabulary's text
embeddings: ``text_basis`` (text_dim, dim) holds an orthonormal basis of that span, a text
embedding ``t`` is ``text_basis.T @ t`` there, and a pixel feature ``f`` scores a text by
``f . (text_basis.T @ t)``, which equals the cosine in the full text space for features in the
span (LSeg's per-pixel logits, ``f . t / tau``). Only the image side is trained; the text
encoder stays frozen.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

IN_CHANNELS = 7  # r, g, b, height, low height, normal-up, valid
HEIGHT_RANGE = (-0.2, 2.6)  # metres; heights are clipped to this range
LOW_HEIGHT = 0.05  # metres: the low-height channel spans 0 to this (a rug or mat stands ~1-2 cm off the floor)
RGB_MEAN, RGB_STD = 0.5, 0.25
INPUT_REDUCE = 2  # the network sees frames at half resolution (block means)


def frame_inputs(rgb: np.ndarray, depth: np.ndarray, pose: np.ndarray, intrinsics: np.ndarray,
                 reduce: int = INPUT_REDUCE) -> np.ndarray:
    """(7, H / reduce, W / reduce) float32 network input of one frame (see the module docstring).

    ``depth`` is metres along the optical axis (inf where nothing was hit); ``pose`` the (7,)
    camera pose (OpenCV frame: x right, y down, z forward) in the world; ``intrinsics`` its K.
    The channels are computed at the frame's resolution, then averaged over ``reduce`` x
    ``reduce`` blocks (the network sees 80 x 60 for the map's 160 x 120 camera).
    """
    from lovmm.mapping.camera import rotation_matrix

    h, w = depth.shape
    valid = np.isfinite(depth)
    z = np.where(valid, depth, 0.0).astype(np.float64)
    v, u = np.mgrid[0:h, 0:w]
    x = (u + 0.5 - intrinsics[0, 2]) / intrinsics[0, 0] * z
    y = (v + 0.5 - intrinsics[1, 2]) / intrinsics[1, 1] * z
    rot = rotation_matrix(pose[3:])
    pts = np.stack([x, y, z], axis=-1) @ rot.T + np.asarray(pose[:3], dtype=np.float64)  # (H, W, 3) world
    height = np.clip(np.where(valid, pts[..., 2], 0.0), *HEIGHT_RANGE)
    # surface normal from neighbouring points; its world z says "horizontal surface" (1) or "wall" (0)
    du = np.zeros_like(pts)
    dv = np.zeros_like(pts)
    du[:, 1:-1] = pts[:, 2:] - pts[:, :-2]
    dv[1:-1] = pts[2:] - pts[:-2]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1)
    up = np.where(norm > 1e-9, np.abs(n[..., 2]) / np.maximum(norm, 1e-12), 0.0)
    up[~valid] = 0.0
    out = np.empty((IN_CHANNELS, h, w), dtype=np.float32)
    out[:3] = (np.moveaxis(rgb, -1, 0).astype(np.float32) / 255.0 - RGB_MEAN) / RGB_STD
    out[3] = height
    out[4] = np.clip(height, 0.0, LOW_HEIGHT) / LOW_HEIGHT
    out[5] = up
    out[6] = valid
    if reduce > 1:
        hh, ww = h // reduce, w // reduce
        out = out[:, : hh * reduce, : ww * reduce].reshape(IN_CHANNELS, hh, reduce, ww, reduce).mean(axis=(2, 4))
    return np.ascontiguousarray(out, dtype=np.float32)


def reduce_labels(labels: np.ndarray, reduce: int = INPUT_REDUCE) -> np.ndarray:
    """Labels (..., H, W) at the input's reduced resolution: the pixel at each block's centre."""
    if reduce <= 1:
        return labels
    h, w = labels.shape[-2:]
    return labels[..., reduce // 2 : (h // reduce) * reduce : reduce, reduce // 2 : (w // reduce) * reduce : reduce]


def _cbr(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class PixelEmbedderNet(nn.Module):
    """Encoder-decoder giving a unit ``dim``-d feature per pixel at a quarter of the input resolution."""

    def __init__(self, dim: int, widths: tuple[int, ...] = (24, 48, 64, 96), text_dim: int = 384) -> None:
        super().__init__()
        if len(widths) != 4 or min(widths) < 1:
            raise ValueError(f"widths must be four positive channel counts (stride 2, 4, 8, 16), got {widths}")
        if dim < 1:
            raise ValueError(f"the feature dimension must be positive, got {dim}")
        self.dim, self.widths, self.text_dim = int(dim), tuple(int(w) for w in widths), int(text_dim)
        w1, w2, w3, w4 = self.widths
        self.enc1 = nn.Sequential(_cbr(IN_CHANNELS, w1, 2), _cbr(w1, w1))
        self.enc2 = nn.Sequential(_cbr(w1, w2, 2), _cbr(w2, w2))
        self.enc3 = nn.Sequential(_cbr(w2, w3, 2), _cbr(w3, w3))
        self.enc4 = nn.Sequential(_cbr(w3, w4, 2), _cbr(w4, w4, dilation=2), _cbr(w4, w4, dilation=4))
        self.lat3 = nn.Conv2d(w3, w4, 1)
        self.dec3 = _cbr(w4, w3)
        self.lat2 = nn.Conv2d(w2, w3, 1)
        self.dec2 = _cbr(w3, w2)
        self.head = nn.Conv2d(w2, self.dim, 1)
        # the orthonormal basis of the vocabulary's text span (a buffer: saved with the weights, not trained)
        self.register_buffer("text_basis", torch.eye(self.text_dim, self.dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, 7, H, W) inputs -> (B, dim, ceil(H/4), ceil(W/4)) unit features."""
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        e4 = self.enc4(e3)
        d = F.interpolate(e4, size=e3.shape[-2:], mode="bilinear", align_corners=False) + self.lat3(e3)
        d = self.dec3(d)
        d = F.interpolate(d, size=e2.shape[-2:], mode="bilinear", align_corners=False) + self.lat2(e2)
        d = self.dec2(d)
        return F.normalize(self.head(d), dim=1)

    def project_text(self, text: torch.Tensor) -> torch.Tensor:
        """(n, text_dim) unit text embeddings -> (n, dim) in the feature space (norm <= 1, not renormalised)."""
        return text @ self.text_basis


def text_basis(embeddings: np.ndarray, tol: float = 1e-4) -> np.ndarray:
    """(d, k) orthonormal basis of the span of ``embeddings`` (n, d) rows (k = their rank)."""
    u, s, _ = np.linalg.svd(np.asarray(embeddings, dtype=np.float64).T, full_matrices=False)
    k = int((s > tol * s.max()).sum())
    return u[:, :k].astype(np.float32)
