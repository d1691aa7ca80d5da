"""The two-stream FCN (paper §3.3, Fig. 3) and the pick / place networks built from it.

A *stream spec* is a plain dict (so configs stay a few lines)::

    {"spatial": {"name": "transporter-resnet", "bottleneck": True},   # or None
     "semantic": {"name": "clip-rn50", "pretrained": "openai"},       # or None (image only)
     "text": {"name": "clip-text", "pretrained": "openai"},           # or {"name": "none"}
     "lang_fusion": {"name": "lang-product"},                        # default
     "lateral_fusion": {"name": "lateral-concat"},                   # default
     "lateral": "nearest"}                                           # or "same-stride"

Two-stream: the semantic decoder's features are multiplied by the projected sentence
embedding after each decoder layer and fused laterally with the spatial decoder's features of
the same stride (the encoders' interface is in :mod:`lovmm.models.encoders`). Which levels pair
(``lateral``): ``"nearest"`` (the default) fuses every semantic level with the spatial level of
the nearest stride (resized); ``"same-stride"`` (CLIPort) pairs the levels from the finest one
up while their strides agree, and the semantic levels left over (CLIPort's stride-32 level) get
no lateral fusion. Image-only
(``semantic: None``): the spatial stream alone, no language. Semantic-only (``spatial: None``):
language-conditioned semantic stream without lateral fusion.

One text encoder serves the whole agent (it is frozen); each FCN (f_pick, ψ, φ) has its own
streams. Frozen CLIP trunks of equal weights are shared between the FCNs and their outputs
reused for the same image within a step (pick and query both read the pick image).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from lovmm.models.preprocess import rgb_input, spatial_input
from lovmm.registry import CROPS, ENCODERS, FUSIONS, HEADS, TEXT_ENCODERS, RegistryError

STREAM_KEYS = ("spatial", "semantic", "text", "lang_fusion", "lateral_fusion", "lateral")
LATERAL_PAIRINGS = ("nearest", "same-stride")
DEFAULT_LANG_FUSION = {"name": "lang-product"}
DEFAULT_LATERAL_FUSION = {"name": "lateral-concat"}


def check_stream_spec(spec: Mapping[str, Any]) -> dict[str, Any]:
    """Validate a stream spec; an unknown key or an empty spec is one clear ValueError."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"stream must be a mapping with keys {', '.join(STREAM_KEYS)}, not {type(spec).__name__}")
    unknown = [k for k in spec if k not in STREAM_KEYS]
    if unknown:
        raise ValueError(f"stream has unknown key(s) {', '.join(map(repr, unknown))}; known keys: {', '.join(STREAM_KEYS)}")
    spec = dict(spec)
    if not spec.get("spatial") and not spec.get("semantic"):
        raise ValueError("stream needs a 'spatial' and/or a 'semantic' encoder")
    if spec.get("lateral", "nearest") not in LATERAL_PAIRINGS:
        raise ValueError(f"stream lateral must be one of {', '.join(map(repr, LATERAL_PAIRINGS))}, not {spec['lateral']!r}")
    return spec


def build_text_encoder(spec: Mapping[str, Any]) -> nn.Module:
    """The agent's one text encoder from a stream spec ('none' when the stream is image-only)."""
    spec = check_stream_spec(spec)
    text = spec.get("text")
    if not spec.get("semantic") or text is None:
        return TEXT_ENCODERS.build("none")
    return TEXT_ENCODERS.build(text)


def _nearest_level(strides: tuple[int, ...], stride: int) -> int:
    return min(range(len(strides)), key=lambda i: abs(math.log2(strides[i]) - math.log2(stride)))


def lateral_levels(sem_strides: tuple[int, ...], sp_strides: tuple[int, ...], pairing: str = "nearest") -> list[int | None]:
    """For each semantic level, the spatial level it is fused with (None: no lateral fusion)."""
    if pairing == "nearest":
        return [_nearest_level(sp_strides, s) for s in sem_strides]
    out: list[int | None] = [None] * len(sem_strides)
    i, j = len(sem_strides) - 1, len(sp_strides) - 1
    while i >= 0 and j >= 0 and sem_strides[i] == sp_strides[j]:
        out[i] = j
        i, j = i - 1, j - 1
    if not any(v is not None for v in out):
        raise ValueError(
            f"lateral 'same-stride' pairs no level: semantic strides {tuple(sem_strides)}, spatial {tuple(sp_strides)}"
        )
    return out


class Stream(nn.Module):
    """One FCN: spatial and/or semantic stream with language and lateral fusion -> (B, C, H, W)."""

    def __init__(self, spec: Mapping[str, Any], lang_dim: int) -> None:
        super().__init__()
        spec = check_stream_spec(spec)
        self.spatial = ENCODERS.build(spec["spatial"]) if spec.get("spatial") else None
        self.semantic = ENCODERS.build(spec["semantic"]) if spec.get("semantic") else None
        for enc, kind in ((self.spatial, "spatial"), (self.semantic, "semantic")):
            if enc is not None and getattr(enc, "kind", None) != kind:
                raise RegistryError(
                    f"stream '{kind}' needs a {kind} encoder, but {type(enc).__name__} has kind {getattr(enc, 'kind', None)!r}"
                )
        multiples = [e.input_multiple for e in (self.spatial, self.semantic) if e is not None]
        self.input_multiple = math.lcm(*multiples)
        self.lang_dim = int(lang_dim)
        self.lang_fusions = nn.ModuleList()
        self.lateral_fusions = nn.ModuleList()
        self.lateral_levels: list[int | None] = []
        if self.semantic is not None:
            sem_ch, sem_st = self.semantic.decoder_channels, self.semantic.decoder_strides
            if self.lang_dim > 0:
                lang_spec = spec.get("lang_fusion") or DEFAULT_LANG_FUSION
                self.lang_fusions.extend(FUSIONS.build(lang_spec, channels=c, context_channels=self.lang_dim) for c in sem_ch)
            if self.spatial is not None:
                lat_spec = spec.get("lateral_fusion") or DEFAULT_LATERAL_FUSION
                sp_ch, sp_st = self.spatial.decoder_channels, self.spatial.decoder_strides
                self.lateral_levels = lateral_levels(sem_st, sp_st, spec.get("lateral", "nearest"))
                self.lateral_fusions.extend(
                    nn.Identity() if j is None else FUSIONS.build(lat_spec, channels=c, context_channels=sp_ch[j])
                    for c, j in zip(sem_ch, self.lateral_levels)
                )
            self.out_channels = sem_ch[-1]
        else:
            self.out_channels = self.spatial.decoder_channels[-1]

    def forward(
        self, image: torch.Tensor, lang: torch.Tensor, trunk_cache: dict | None = None
    ) -> torch.Tensor:
        """(B, 4, H, W) image and (B, lang_dim) embedding -> (B, out_channels, H, W) features."""
        h, w = image.shape[-2:]
        # identify the caller's image before padding/format copies make new tensors
        cache_key = (image.data_ptr(), tuple(image.shape), image.device)
        source_image = image
        m = self.input_multiple
        ph, pw = (-h) % m, (-w) % m
        if ph or pw:
            image = F.pad(image, (0, pw, 0, ph))
        # channels_last: oneDNN's 3x3 convolutions run ~2x faster in NHWC on CPU (measured), its
        # bfloat16 ones up to 5x (every one reorders NCHW maps in and out)
        image = image.contiguous(memory_format=torch.channels_last)
        spatial = None
        if self.spatial is not None:
            # spatial_input's concatenation with the expanded height comes out NCHW (torch.cat of
            # mixed layouts), and every map after it followed: the spatial stream ran NCHW
            spatial = self.spatial(spatial_input(image).contiguous(memory_format=torch.channels_last))
        if self.semantic is None:
            out = spatial[-1]
        else:

            def condition(level: int, x: torch.Tensor) -> torch.Tensor:
                if self.lang_fusions:
                    x = self.lang_fusions[level](x, lang)
                if spatial is not None and self.lateral_levels[level] is not None:
                    x = self.lateral_fusions[level](x, spatial[self.lateral_levels[level]])
                return x

            rgb = rgb_input(image)
            sem = self.semantic
            if trunk_cache is not None and getattr(sem, "freeze", False) and hasattr(sem, "encode"):
                key = (id(sem.trunk), *cache_key)
                if key not in trunk_cache:
                    # keep the image alive with its features so its address cannot be reused
                    trunk_cache[key] = (source_image, sem.encode(rgb))
                out = sem.decoder(trunk_cache[key][1], condition)[-1]
            else:
                out = sem(rgb, condition)[-1]
        return out[..., :h, :w]


def share_frozen_trunks(streams: list[Stream], specs: list[Mapping[str, Any]]) -> None:
    """Make streams whose semantic encoders are frozen copies of the same weights share one trunk."""
    first: dict[str, nn.Module] = {}
    for stream, spec in zip(streams, specs):
        sem = stream.semantic
        if sem is None or not getattr(sem, "freeze", False) or not hasattr(sem, "trunk"):
            continue
        sem_spec = spec.get("semantic") or {}
        pretrained = sem_spec.get("pretrained", "openai") if isinstance(sem_spec, Mapping) else "openai"
        if pretrained is None:  # random trunks are different weights: sharing would change the model
            key = None
        else:
            key = f"{type(sem).__name__}:{pretrained}"
        if key is None:
            continue
        if key in first:
            sem.trunk = first[key]
        else:
            first[key] = sem.trunk


def _with_defaults(spec: Mapping[str, Any] | str, **defaults: Any) -> dict[str, Any]:
    spec = {"name": spec} if isinstance(spec, str) else dict(spec)
    for k, v in defaults.items():
        spec.setdefault(k, v)
    return spec


class PickNet(nn.Module):
    """f_pick: a stream and the attention head -> pick logits (B, H, W)."""

    def __init__(self, stream: Mapping[str, Any], lang_dim: int, head: Mapping[str, Any] | str = "attention") -> None:
        super().__init__()
        self.stream = Stream(stream, lang_dim)
        self.head = HEADS.build(_with_defaults(head), in_channels=self.stream.out_channels)

    def forward(self, image: torch.Tensor, lang: torch.Tensor, trunk_cache: dict | None = None) -> torch.Tensor:
        return self.head(self.stream(image, lang, trunk_cache))


class PlaceNet(nn.Module):
    """ψ (query) and φ (key) streams, a crop, the transport head and optionally the SE(3) head."""

    def __init__(
        self,
        stream: Mapping[str, Any],
        lang_dim: int,
        crop: Mapping[str, Any] | str = "feature",
        n_rotations: int = 36,
        crop_size: int = 64,
        feature_dim: int = 3,
        correlation: str = "fft",
        se3: Mapping[str, Any] | None = None,
    ) -> None:
        super().__init__()
        self.query = Stream(stream, lang_dim)
        self.key = Stream(stream, lang_dim)
        self.crop = CROPS.build(crop if isinstance(crop, str) else dict(crop))
        self.n_rotations, self.crop_size = int(n_rotations), int(crop_size)
        self.transport = HEADS.build(
            "transport",
            in_channels=self.query.out_channels,
            n_rotations=n_rotations,
            crop_size=crop_size,
            feature_dim=feature_dim,
            correlation=correlation,
        )
        self.se3 = (
            HEADS.build(
                _with_defaults(se3, name="se3"),
                in_channels=self.query.out_channels,
                n_rotations=n_rotations,
                crop_size=crop_size,
            )
            if se3 is not None
            else None
        )
        self.feature_dim = int(feature_dim)
        # the paper's se3 head correlates projected features; se3-local reads the place image
        self._se3_reads_features = self.se3 is not None and getattr(self.se3, "reads", "features") == "features"
        # (rows, cols) of the finer place image the SE(3) head reads, None when it reads none
        self.fine_shape = getattr(self.se3, "fine_shape", None) if self.se3 is not None else None

    def _query_fn(self, trunk_cache: dict | None):
        def query_fn(image: torch.Tensor, lang: torch.Tensor) -> torch.Tensor:
            f = self.query(image, lang, trunk_cache)
            parts = [self.transport.project_query(f)]
            if self._se3_reads_features:
                parts.append(self.se3.project_query(f))
            return torch.cat(parts, dim=1)

        return query_fn

    def forward(
        self,
        pick_image: torch.Tensor,
        place_image: torch.Tensor,
        lang: torch.Tensor,
        pick_px: torch.Tensor,
        place_px: torch.Tensor | None = None,
        place_bin: torch.Tensor | None = None,
        trunk_cache: dict | None = None,
        place_fine: torch.Tensor | None = None,
    ) -> dict[str, torch.Tensor]:
        """Place logits (B, k, H, W) and, with SE(3) heads, (B, 3) roll/pitch/z at the given or best place.

        ``place_px``/``place_bin`` (the expert's during training) choose where the SE(3)
        correlations are read; when None, the argmax of the place logits is used. ``place_fine``:
        the place image at the finer resolution an image-reading SE(3) head asks for
        (``se3.fine_shape``); the head ignores it otherwise.
        """
        d = self.feature_dim
        q = self.crop(self._query_fn(trunk_cache), pick_image, lang, pick_px, self.n_rotations, self.crop_size)
        kf = self.key(place_image, lang, trunk_cache)
        key = self.transport.project_key(kf)
        logits = self.transport(q[:, :, :d], key)
        out = {"place_logits": logits}
        if self.se3 is not None:
            if place_px is None or place_bin is None:
                place_bin, place_px = unravel_place(logits)
            if self._se3_reads_features:
                out["se3"] = self.se3(q[:, :, d:], self.se3.project_key(kf), place_px, place_bin)
            else:
                out["se3"] = self.se3(place_image, place_px, place_bin, place_fine)
            out["place_px"], out["place_bin"] = place_px, place_bin
        return out


def unravel_place(logits: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Argmax of place logits (B, k, H, W) -> (bin (B,), pixel (B, 2))."""
    b, h, w = logits.shape[0], logits.shape[-2], logits.shape[-1]
    idx = logits.reshape(b, -1).argmax(dim=1)
    rot = idx // (h * w)
    rest = idx % (h * w)
    return rot, torch.stack([rest // w, rest % w], dim=1)


def unravel_pick(logits: torch.Tensor) -> torch.Tensor:
    """Argmax of pick logits (B, H, W) -> pixel (B, 2)."""
    b, w = logits.shape[0], logits.shape[-1]
    idx = logits.reshape(b, -1).argmax(dim=1)
    return torch.stack([idx // w, idx % w], dim=1)


def deepcopy_spec(spec: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A plain-dict deep copy of a spec (configs may hand us jsonargparse Namespaces or tuples)."""
    return None if spec is None else copy.deepcopy(dict(spec))
