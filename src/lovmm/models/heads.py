"""Output heads: pick attention, place transport, SE(3) regression (registry ``HEADS``).

Each head is an ``nn.Module`` built as ``Head(in_channels, **options)`` over the final stream
features, with a class attribute ``role`` (``"pick"``, ``"place"`` or ``"se3"``):

* ``attention`` (pick): ``forward(features (B, C, H, W)) -> logits (B, H, W)``.
* ``transport`` (place): ``project_query`` / ``project_key`` (1x1 convs to ``feature_dim``)
  and ``forward(query (B, k, d, c, c), key (B, d, H, W)) -> logits (B, k, H, W)``, the
  cross-correlation of each rotated query kernel with the key map (FFT or grouped conv).
* ``se3``: ``project_query`` / ``project_key`` (1x1 convs to d' channels, split into one group
  per degree of freedom) and ``forward(query (B, k, d', c, c), key (B, d', H, W), place_px (B, 2),
  place_bin (B,)) -> (B, n_dof)``: the per-channel correlations are evaluated only in a window
  around the chosen place (u, v, θ) and each group's values feed an MLP.
* ``se3-local`` (role ``se3``, ``reads = "image"``): ``forward(place image (B, 4, H, W), place_px,
  place_bin, fine=None) -> (B, 3)``, a small CNN on the RGB-D window at the place, optionally cut
  from the place image at a finer ``fine_shape`` and averaged over the window's quarter turns and
  mirrorings; a CPU-scale option, not the paper's head (see ``SE3LocalHead``).
"""

from __future__ import annotations

import math
import warnings

import torch
import torch.nn.functional as F
from torch import nn

from lovmm.models.conv import Conv2d
from lovmm.models.crops import rotated_crops
from lovmm.registry import HEADS

CORRELATIONS = ("fft", "conv")


def _fft_size(n: int) -> int:
    """The smallest 2^a 3^b 5^c >= n (fast sizes for pocketfft/cuFFT)."""
    best = 1 << max(n - 1, 0).bit_length()
    a = 1
    while a < 2 * n:
        b = a
        while b < 2 * n:
            c = b
            while c < 2 * n:
                if c >= n:
                    best = min(best, c)
                c *= 5
            b *= 3
        a *= 2
    return best


def correlate_conv(query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
    """Cross-correlation (B, k, d, c, c) x (B, d, H, W) -> (B, k, H, W) as one grouped conv.

    out[b, r, u, v] = sum_{ch, i, j} query[b, r, ch, i, j] * key[b, ch, u - c//2 + i, v - c//2 + j].
    """
    b, k, d, c, c2 = query.shape
    h, w = key.shape[-2:]
    lo = c // 2
    keypad = F.pad(key, (lo, c2 - 1 - lo, lo, c - 1 - lo))
    # oneDNN's conv for this shape is pathologically slow on CPU (SPEC §6); the native kernel is not
    with warnings.catch_warnings(), torch.backends.mkldnn.flags(enabled=False):
        warnings.simplefilter("ignore")  # flags() warns about TF32 on Intel GPUs, irrelevant here
        out = F.conv2d(keypad.reshape(1, b * d, *keypad.shape[-2:]), query.reshape(b * k, d, c, c2), groups=b)
    return out.reshape(b, k, h, w)


def correlate_fft(query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
    """The same cross-correlation as :func:`correlate_conv`, through real FFTs.

    The 2-D transforms are done one axis at a time, each along the last (contiguous) dimension:
    a real transform of the rows (the query's c rows only, not its zero padding), then, with the
    two spatial axes swapped, a complex transform of the columns; the inverse keeps just the h
    rows that are read before its real transform. The channel sum runs in place of a
    (B, k, d, ...) product. Same values as ``irfft2(rfft2(keypad) * conj(rfft2(query)))`` to float
    rounding, about 1.6x faster forward and 1.5x forward + backward on one thread at 320 x 160,
    k = 36, c = 64 (torch's transforms along a non-last dimension stride through memory).
    """
    c, c2 = query.shape[-2:]
    h, w = key.shape[-2:]
    d = key.shape[1]
    lo = c // 2
    keypad = F.pad(key, (lo, c2 - 1 - lo, lo, c - 1 - lo))  # (B, d, H+c-1, W+c-1)
    s1, s2 = _fft_size(keypad.shape[-2]), _fft_size(keypad.shape[-1])
    dtype = key.dtype
    work = torch.float64 if dtype == torch.float64 else torch.float32  # no half-precision FFTs

    def spectrum(x: torch.Tensor) -> torch.Tensor:  # (..., rows, cols) real -> (..., s2//2+1, s1)
        return torch.fft.fft(torch.fft.rfft(x.to(work), n=s2, dim=-1).transpose(-1, -2), n=s1, dim=-1)

    # unbind, not indexing: its backward stacks the channels' gradients into one tensor (indexing's
    # fills a zero spectrum per channel and adds them up)
    kf = spectrum(keypad).unsqueeze(1).unbind(2)  # d x (B, 1, F2, S1)
    qf = spectrum(query).conj().unbind(2)  # d x (B, k, F2, S1)
    prod = kf[0] * qf[0]
    for ch in range(1, d):
        prod = prod + kf[ch] * qf[ch]  # (B, k, F2, S1)
    rows = torch.fft.ifft(prod, dim=-1)[..., :h].transpose(-1, -2)  # (B, k, h, F2)
    out = torch.fft.irfft(rows, n=s2, dim=-1)[..., :w]
    return out.to(dtype)


def correlate(query: torch.Tensor, key: torch.Tensor, method: str = "fft") -> torch.Tensor:
    """Cross-correlate rotated query kernels with key maps by ``method`` ('fft' or 'conv')."""
    if method == "fft":
        return correlate_fft(query, key)
    if method == "conv":
        return correlate_conv(query, key)
    raise ValueError(f"correlation must be one of {', '.join(CORRELATIONS)}, not {method!r}")


def window_correlation(query: torch.Tensor, key: torch.Tensor, centers: torch.Tensor, window: int) -> torch.Tensor:
    """Per-channel correlations (B, r, C, w, w) of kernels (B, r, C, c, c) in a w x w window.

    Value at window offset (a, b) is the correlation at pixel ``centers + (a - w//2, b - w//2)``,
    with the same alignment as :func:`correlate_conv` but not summed over channels; only the
    w^2 positions that are read are ever computed.
    """
    bsz, c, c2 = query.shape[0], query.shape[-2], query.shape[-1]
    span = window + c - 1
    lo = c // 2 + window // 2
    keypad = F.pad(key, (lo, span, lo, span))
    rows = centers[:, 0].long()[:, None] + torch.arange(span, device=key.device)  # (B, span)
    cols = centers[:, 1].long()[:, None] + torch.arange(span, device=key.device)
    bidx = torch.arange(bsz, device=key.device)[:, None, None]
    region = keypad.permute(0, 2, 3, 1)[bidx, rows[:, :, None], cols[:, None, :]]  # (B, span, span, C)
    region = region.permute(0, 3, 1, 2)  # (B, C, span, span)
    patches = region.unfold(2, c, 1).unfold(3, c2, 1)  # (B, C, w, w, c, c)
    return torch.einsum("bcuvij,brcij->brcuv", patches, query)


@HEADS.register("attention")
class AttentionHead(nn.Module):
    """Pick head: a 1x1 conv to one logit per pixel; cross-entropy over the H x W pixels."""

    role = "pick"

    def __init__(self, in_channels: int) -> None:
        super().__init__()
        self.conv = Conv2d(in_channels, 1, 1)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.conv(features)[:, 0]

    @staticmethod
    def loss(logits: torch.Tensor, pick_px: torch.Tensor) -> torch.Tensor:
        """Cross-entropy of the pick logits (B, H, W) against one-hot expert pixels (B, 2)."""
        b, h, w = logits.shape
        target = pick_px[:, 0].long() * w + pick_px[:, 1].long()
        return F.cross_entropy(logits.reshape(b, h * w), target)


@HEADS.register("transport")
class TransportHead(nn.Module):
    """Place head: 1x1 projections to ``feature_dim`` and correlation of k rotated query crops."""

    role = "place"

    def __init__(
        self,
        in_channels: int,
        n_rotations: int = 36,
        crop_size: int = 64,
        feature_dim: int = 3,
        correlation: str = "fft",
    ) -> None:
        super().__init__()
        if correlation not in CORRELATIONS:
            raise ValueError(f"correlation must be one of {', '.join(CORRELATIONS)}, not {correlation!r}")
        self.n_rotations, self.crop_size, self.feature_dim = int(n_rotations), int(crop_size), int(feature_dim)
        self.correlation = correlation
        self.project_query = Conv2d(in_channels, feature_dim, 1)
        self.project_key = Conv2d(in_channels, feature_dim, 1)

    def forward(self, query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
        return correlate(query, key, self.correlation)

    @staticmethod
    def loss(logits: torch.Tensor, place_px: torch.Tensor, place_bin: torch.Tensor) -> torch.Tensor:
        """Cross-entropy over place pixels x rotations (B, k, H, W) against one-hot expert labels."""
        b, k, h, w = logits.shape
        target = place_bin.long() * (h * w) + place_px[:, 0].long() * w + place_px[:, 1].long()
        return F.cross_entropy(logits.reshape(b, k * h * w), target)


class _HuberPerDof:
    """The SE(3) heads' loss: Huber (δ = ``huber_delta``) per degree of freedom on ``dof * target_scale``."""

    dofs: tuple[str, ...]
    huber_delta: float
    target_scale: torch.Tensor

    def loss(self, pred: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """Huber loss (δ = huber_delta) per degree of freedom: {dof: loss}."""
        scale = self.target_scale.to(pred.dtype)
        p, t = pred * scale, target.to(pred.dtype) * scale
        return {dof: F.huber_loss(p[:, i], t[:, i], delta=self.huber_delta) for i, dof in enumerate(self.dofs)}


@HEADS.register("se3")
class SE3Head(_HuberPerDof, nn.Module):
    """Roll, pitch and z regression: d' = 24 channels in 3 groups, windowed correlations, one MLP each."""

    role = "se3"

    def __init__(
        self,
        in_channels: int,
        n_rotations: int = 36,
        crop_size: int = 64,
        channels: int = 24,
        dofs: tuple[str, ...] = ("roll", "pitch", "z"),
        window: int = 7,
        rot_window: int = 1,
        hidden: int = 128,
        huber_delta: float = 1.0,
        target_scale: tuple[float, ...] = (1.0, 1.0, 10.0),
    ) -> None:
        super().__init__()
        if channels % len(dofs):
            raise ValueError(f"se3 channels ({channels}) must split evenly into the {len(dofs)} dofs {dofs}")
        if window % 2 == 0:
            raise ValueError(f"se3 window must be odd (centred on the place pixel), got {window}")
        self.n_rotations, self.crop_size, self.channels = int(n_rotations), int(crop_size), int(channels)
        self.dofs = tuple(dofs)
        self.group = channels // len(dofs)
        self.window, self.rot_window, self.huber_delta = int(window), int(rot_window), float(huber_delta)
        if len(target_scale) != len(dofs):
            raise ValueError(f"se3 target_scale needs one factor per dof {dofs}, got {tuple(target_scale)}")
        # The MLPs regress dof * scale (z in decimetres by default) so that a Huber loss with
        # delta 1 sees errors of a useful size; outputs are returned in physical units.
        self.register_buffer("target_scale", torch.tensor([float(s) for s in target_scale]), persistent=False)
        self.project_query = Conv2d(in_channels, channels, 1)
        self.project_key = Conv2d(in_channels, channels, 1)
        n_in = self.group * (2 * rot_window + 1) * window * window
        self.mlps = nn.ModuleDict(
            {
                dof: nn.Sequential(
                    nn.Linear(n_in, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, hidden), nn.ReLU(inplace=True),
                    nn.Linear(hidden, 1),
                )
                for dof in self.dofs
            }
        )

    def forward(
        self, query: torch.Tensor, key: torch.Tensor, place_px: torch.Tensor, place_bin: torch.Tensor
    ) -> torch.Tensor:
        b, k = query.shape[:2]
        offsets = torch.arange(-self.rot_window, self.rot_window + 1, device=query.device)
        bins = (place_bin.long()[:, None] + offsets) % k  # (B, r)
        q = query[torch.arange(b, device=query.device)[:, None], bins]  # (B, r, d', c, c)
        corr = window_correlation(q, key, place_px, self.window) / self.crop_size  # (B, r, d', w, w)
        out = []
        for g, dof in enumerate(self.dofs):
            x = corr[:, :, g * self.group : (g + 1) * self.group].reshape(b, -1)
            out.append(self.mlps[dof](x)[:, 0])
        return torch.stack(out, dim=1) / self.target_scale.to(query.dtype)



@HEADS.register("se3-local")
class SE3LocalHead(_HuberPerDof, nn.Module):
    """Roll, pitch and z from the place image itself: a small CNN on the RGB-D window at the place.

    A CPU-scale option, not the paper's head. The ``se3`` head reads correlations of 1x1-projected
    stream features, and at 64 x 32 pixels a 30-degree tilt of a 6 cm bowl changes those little:
    trained for 15 CPU minutes it predicts the mean tilt for every sample. This head reads the
    raw heights (and colours) in a ``size`` x ``size`` window around the place pixel, unrotated,
    and regresses the tool axis in the observation frame as ``(a, b, 1) / |(a, b, 1)|`` plus z.
    Roll and pitch then follow exactly for the place bin's yaw (the frame ``tilt_at_yaw`` gives
    the labels in), so the network never has to learn the yaw, only the surface's slope.

    ``forward(image (B, 4, H, W) RGB in [0, 1] + height in metres, place_px (B, 2), place_bin (B,),
    fine=None) -> (B, 3)`` roll, pitch, z. The class attribute ``reads = "image"`` tells ``PlaceNet``
    to pass the place image instead of projected features.

    ``fine_shape`` (rows, cols), e.g. ``[160, 80]`` for a 64 x 32 model: the window is cut from the
    place observation at this finer resolution (``fine``, block-reduced from the render the way
    the model's own input is), centred on the place pixel's centre. At 64 x 32 a 6 cm bowl is 4
    pixels wide; at 160 x 80 it is 10, and its tilt can be read from its rim. The streams, the
    transport and the pick still run at the model's ``image_shape``. ``symmetrize``: average the
    prediction over the 8 quarter turns and mirrorings of the window (each turned back), so the
    head is equivariant to them by construction rather than only by augmentation. ``jitter``: in
    training only, move each sample's window centre by a random whole number of pixels in
    [-jitter, jitter] along each axis (pixels of the image the window is cut from; the labels stay
    those of the true place). At test the window sits under the pixel the transport chose, which
    may be a model pixel (2.5 fine pixels at 160 x 80) or more off the true place, so the head
    should not rely on the exact centring it saw in training.
    """

    role = "se3"
    reads = "image"
    dofs = ("roll", "pitch", "z")

    def __init__(
        self,
        in_channels: int,
        n_rotations: int = 36,
        crop_size: int = 64,
        size: int = 13,
        widths: tuple[int, int] = (16, 32),
        hidden: int = 64,
        height_scale: float = 0.05,
        huber_delta: float = 1.0,
        target_scale: tuple[float, ...] = (1.0, 1.0, 10.0),
        fine_shape: tuple[int, int] | None = None,
        symmetrize: bool = False,
        jitter: int = 0,
    ) -> None:
        super().__init__()
        del in_channels, crop_size  # the head reads the image, not the stream features
        if isinstance(jitter, bool) or not isinstance(jitter, int) or jitter < 0:
            raise ValueError(f"se3-local jitter must be a whole number of pixels >= 0, got {jitter!r}")
        self.jitter = int(jitter)
        if fine_shape is not None and (len(fine_shape) != 2 or min(int(v) for v in fine_shape) < 1):
            raise ValueError(f"se3-local fine_shape must be [rows, cols] of the finer place image, got {fine_shape}")
        self.fine_shape = None if fine_shape is None else (int(fine_shape[0]), int(fine_shape[1]))
        self.symmetrize = bool(symmetrize)
        if size % 2 == 0 or size < 3:
            raise ValueError(f"se3-local size must be odd and >= 3 (centred on the place pixel), got {size}")
        if len(target_scale) != len(self.dofs):
            raise ValueError(f"se3-local target_scale needs one factor per dof {self.dofs}, got {tuple(target_scale)}")
        self.n_rotations, self.size = int(n_rotations), int(size)
        self.height_scale, self.huber_delta = float(height_scale), float(huber_delta)
        self.register_buffer("target_scale", torch.tensor([float(s) for s in target_scale]), persistent=False)
        w1, w2 = (int(w) for w in widths)
        self.cnn = nn.Sequential(
            nn.Conv2d(5, w1, 3, padding=1), nn.ReLU(inplace=True),
            nn.Conv2d(w1, w2, 3, padding=1, stride=2), nn.ReLU(inplace=True),
            nn.Conv2d(w2, w2, 3, padding=1), nn.ReLU(inplace=True),
        )
        n = (self.size + 1) // 2
        self.mlp = nn.Sequential(
            nn.Flatten(), nn.Linear(w2 * n * n, hidden), nn.ReLU(inplace=True), nn.Linear(hidden, 3)
        )

    def window(self, image: torch.Tensor, place_px: torch.Tensor) -> torch.Tensor:
        """(B, 5, size, size) window of the image around ``place_px`` (zeros outside), normalised:
        colour centred on 0.5, then heights relative to the place pixel's (the slope) and absolute
        (the raise), both over ``height_scale`` metres."""
        r = self.size // 2
        if self.training and self.jitter > 0:
            shift = torch.randint(-self.jitter, self.jitter + 1, place_px.shape, device=place_px.device)
            place_px = place_px + shift.to(place_px.dtype)
        win = rotated_crops(image, place_px, 1, self.size)[:, 0]  # bin 0: the pixels as they are
        centre = win[:, 3:4, r : r + 1, r : r + 1]
        height = win[:, 3:4] / self.height_scale
        return torch.cat([win[:, :3] - 0.5, height - centre / self.height_scale, height], dim=1)

    def fine_window(self, image: torch.Tensor, place_px: torch.Tensor, fine: torch.Tensor | None) -> torch.Tensor:
        """The window the head reads: from ``image`` at ``place_px``, or with ``fine_shape`` from ``fine``
        at the fine pixel under the centre of the model pixel ``place_px``."""
        if self.fine_shape is None:
            return self.window(image, place_px)
        if fine is None:
            raise ValueError(
                f"se3-local with fine_shape {list(self.fine_shape)} needs the place image at that resolution "
                "(place_fine); give the DemoDataModule place_fine_shape (the demo data configs take it from "
                "model.se3.fine_shape)"
            )
        if tuple(fine.shape[-2:]) != self.fine_shape:
            raise ValueError(
                f"place_fine is {tuple(fine.shape[-2:])} pixels but this se3-local head reads {self.fine_shape}"
            )
        q = fine.shape[-2] / image.shape[-2]
        if abs(fine.shape[-1] / image.shape[-1] - q) > 1e-9:
            raise ValueError(
                f"place_fine {tuple(fine.shape[-2:])} is not one scale of the place image {tuple(image.shape[-2:])}"
            )
        # the centre of model pixel p lies at fine coordinate (p + 0.5) q - 0.5; rounded, floor((p + 0.5) q)
        centre = torch.floor((place_px.to(torch.float64) + 0.5) * q).to(torch.long)
        return self.window(fine, centre)

    @staticmethod
    def _d4(win: torch.Tensor) -> torch.Tensor:
        """(8 B, C, S, S): the window turned by k quarter turns (k = 0..3), then the same mirrored in columns."""
        mirrored = torch.flip(win, dims=[3])
        return torch.cat([torch.rot90(w, k, dims=(2, 3)) for w in (win, mirrored) for k in range(4)])

    @staticmethod
    def _undo_d4(a: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(8, B) axis components predicted on ``_d4``'s copies, each turned back to the window's frame.

        ``rot90`` by k moves offset (row, col) to k times (-col, row); a slope turns with it, so the
        copy's (a, b) goes back by k times (a, b) -> (b, -a), then a mirrored copy's b changes sign.
        """
        outs_a, outs_b = [], []
        for g in range(8):
            x, y = a[g], b[g]
            for _ in range(g % 4):
                x, y = y, -x
            if g >= 4:
                y = -y
            outs_a.append(x)
            outs_b.append(y)
        return torch.stack(outs_a).mean(0), torch.stack(outs_b).mean(0)

    def axis(
        self, image: torch.Tensor, place_px: torch.Tensor, fine: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(a, b, z') each (B,): the tool axis (a, b, 1) in the observation frame (a along rows, b along
        columns) and z times ``target_scale[2]``, read from the window at ``place_px``."""
        win = self.fine_window(image, place_px, fine).to(self.mlp[1].weight.dtype)
        if not self.symmetrize:
            out = self.mlp(self.cnn(win))
            return out[:, 0], out[:, 1], out[:, 2]
        out = self.mlp(self.cnn(self._d4(win))).view(8, win.shape[0], 3)
        a, b = self._undo_d4(out[..., 0], out[..., 1])
        return a, b, out[..., 2].mean(0)

    def forward(
        self, image: torch.Tensor, place_px: torch.Tensor, place_bin: torch.Tensor, fine: torch.Tensor | None = None
    ) -> torch.Tensor:
        a, b, z = self.axis(image, place_px, fine)
        # the tool axis (a, b, 1) turned into the bin's frame: Rz(-yaw) (a, b)
        yaw = place_bin.to(a.dtype) * (2 * math.pi / self.n_rotations)
        c, s = torch.cos(yaw), torch.sin(yaw)
        ax, ay = c * a + s * b, -s * a + c * b
        norm = torch.sqrt(1.0 + ax * ax + ay * ay)
        roll = -torch.asin((ay / norm).clamp(-1.0, 1.0))
        pitch = torch.atan2(ax, torch.ones_like(ax))
        return torch.stack([roll, pitch, z / self.target_scale[2].to(a.dtype)], dim=1)

