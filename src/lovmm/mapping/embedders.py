"""Pixel-embedder plugins (``MAP_EMBEDDERS``): per-pixel features that go into the map cells.

An embedder turns one ``Frame`` into a ``PixelEmbedding`` and embeds text into the same space,
so the map can be queried with a phrase:

- ``lseg-tiny`` (the default, ``DEFAULT_EMBEDDER``; registered by ``lovmm.perception.embedder``,
  which sits above the map): a learned open-vocabulary pixel embedder
  trained the LSeg way on frames of the seen scenes (``lovmm.perception``): a small RGB-D
  encoder-decoder gives a feature per pixel in the frozen MiniLM text space, so any phrase can
  be scored against it. It reads colour, depth and the camera pose -- never the segmentation.
  ``weights``: a .safetensors file or a ``lovmm fit`` .ckpt (default: the weights shipped in
  the package, ``lovmm/perception/weights/lseg_tiny.safetensors``).
- ``lseg-tiny-withheld``: the same network and training with the fixtures and containers only
  the unseen scenes have (sink, dresser, basket, washing machine, ...) withheld from its labels
  (``lovmm.perception.data.WITHHELD_UNSEEN``): it can find them only through text similarity.
  Default weights ``lovmm/perception/weights/lseg_tiny_withheld.safetensors``. Each shipped
  file's training label categories are in the JSON card beside it
  (``lovmm.perception.weights.shipped_card``) and in ``info()["trained_labels"]``.
- ``semantic``: the ground-truth oracle. The simulator's segmentation gives each pixel its body,
  the scene's ``categories`` its simulator category, the vocabulary's label table
  (``lovmm.mapping.vocabulary``) its generic name ("bedroom sofa" -> "sofa"), and a text
  encoder (TEXT_ENCODERS, default ``minilm``) embeds the names; a pixel's feature is its
  name's text embedding. It measures the map/query/navigation pipeline with perfect perception.
- ``clip-dense``: dense per-pixel image features of an open_clip ResNet (MaskCLIP-style: the
  trunk's last feature map goes through the attention pool's value and output projections
  without the pooling, which puts every location in CLIP's joint image-text space), upsampled
  to the frame; text goes through the same CLIP model's text tower. Needs real CLIP weights to
  mean anything (``pretrained``: an open_clip tag from the local cache or a checkpoint path;
  ``null`` = random weights, explicitly, with a warning in the log).

``embedder_spec("lseg-tiny:PATH")`` turns a command-line value into a plugin spec. A new
embedder subclasses ``PixelEmbedder`` and registers with ``@MAP_EMBEDDERS.register``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from lovmm.errors import LovmmError
from lovmm.mapping.camera import Frame
from lovmm.mapping.text import DEFAULT_TEXT_ENCODER, encode_texts
from lovmm.registry import MAP_EMBEDDERS

log = logging.getLogger(__name__)

OTHER = "other"
SEG_UID_MASK = (1 << 24) - 1
DEFAULT_EMBEDDER = "lseg-tiny"
WEIGHTS_ARG = {"lseg-tiny": "weights", "lseg-tiny-withheld": "weights", "clip-dense": "pretrained"}  # what NAME:PATH sets


def embedder_spec(value: str | Mapping[str, Any]) -> str | dict[str, Any]:
    """A MAP_EMBEDDERS spec from a command-line value: ``NAME`` or ``NAME:PATH`` (``lseg-tiny:runs/x.ckpt``).

    ``PATH`` is the plugin's weights argument (``weights`` for lseg-tiny, ``pretrained`` for
    clip-dense); a mapping passes through.
    """
    if not isinstance(value, str):
        return dict(value)
    name, sep, path = value.partition(":")
    name = name.strip()
    if not name:
        raise EmbedderError(f"embedder {value!r}: give a name such as {DEFAULT_EMBEDDER} or {DEFAULT_EMBEDDER}:PATH")
    if not sep:
        return name
    if name not in WEIGHTS_ARG:
        raise EmbedderError(f"embedder '{name}' takes no weights path; NAME:PATH works for {', '.join(WEIGHTS_ARG)}")
    if not path.strip():
        raise EmbedderError(f"embedder {value!r}: the path after ':' is empty")
    return {"name": name, WEIGHTS_ARG[name]: path.strip()}


class EmbedderError(LovmmError, ValueError):
    """An embedder used before it knows the scene, or given input it cannot embed."""


@dataclass
class PixelEmbedding:
    """Per-pixel features of a frame: either category codes into a codebook, or dense features.

    ``codes`` (H, W) int32 indexes rows of ``codebook`` (K, C) (-1 = no feature); ``dense`` is an
    (h, w, C) float32 map (any resolution; the builder samples it at each pixel).
    """

    codes: np.ndarray | None = None
    codebook: np.ndarray | None = None
    dense: np.ndarray | None = None

    @property
    def dim(self) -> int:
        """Feature dimension."""
        src = self.codebook if self.codebook is not None else self.dense
        return int(src.shape[-1])


class PixelEmbedder:
    """Base class: ``prepare(categories)`` once per scene, then ``embed(frame)`` per frame."""

    dim: int = 0

    def prepare(self, categories: Mapping[Any, str]) -> None:
        """Learn the scene's categories (body uid or (uid, link) -> name) before embedding frames."""

    def embed(self, frame: Frame) -> PixelEmbedding:
        """Per-pixel features of ``frame``."""
        raise NotImplementedError

    def embed_text(self, texts: Sequence[str]) -> np.ndarray:
        """(n, dim) L2-normalised embeddings of ``texts`` in the pixel-feature space."""
        raise NotImplementedError

    def spec(self) -> dict[str, Any]:
        """The config that rebuilds this embedder (stored in the map, used to embed queries)."""
        return {"name": getattr(type(self), "registry_name", type(self).__name__)}

    def info(self) -> dict[str, Any]:
        """What the map records about the embedder besides its spec: whether it is an oracle, its weights."""
        return {"oracle": False}

    @property
    def needs_link_segmentation(self) -> bool:
        """Whether frames must carry link indices in their segmentation."""
        return False


@MAP_EMBEDDERS.register("semantic")
class SemanticEmbedder(PixelEmbedder):
    """Ground-truth perception (an oracle): segmentation -> generic category name -> text embedding."""

    def __init__(self, text_encoder: str = DEFAULT_TEXT_ENCODER, vocabulary: str | None = None) -> None:
        from lovmm.mapping.vocabulary import load_vocabulary

        self.text_encoder = text_encoder
        self.vocabulary_path = vocabulary
        self.vocabulary = load_vocabulary(vocabulary)
        self.names: list[str] = []
        self.codebook: np.ndarray | None = None
        self._body_keys = np.zeros(0, dtype=np.int64)
        self._body_codes = np.zeros(0, dtype=np.int32)
        self._link_keys = np.zeros(0, dtype=np.int64)
        self._link_codes = np.zeros(0, dtype=np.int32)
        self.dim = 0

    def prepare(self, categories: Mapping[Any, str]) -> None:
        """Embed the generic names of the scene's categories (plus "other" for unlisted bodies) once."""
        categories = {k: self.vocabulary.generic_label(v) for k, v in categories.items()}
        names = sorted(set(categories.values()) | {OTHER})
        self.names = names
        index = {n: i for i, n in enumerate(names)}
        self.codebook = encode_texts(names, self.text_encoder)
        self.dim = int(self.codebook.shape[1])
        if self.dim == 0:
            raise EmbedderError(
                f"semantic embedder: text encoder '{self.text_encoder}' gives 0-d embeddings; "
                "use a language encoder such as 'minilm' or 'clip-text'"
            )
        body = sorted((int(k), index[v]) for k, v in categories.items() if not isinstance(k, tuple))
        link = sorted((int(k[0]) + ((int(k[1]) + 1) << 24), index[v]) for k, v in categories.items() if isinstance(k, tuple))
        self._body_keys = np.array([k for k, _ in body], dtype=np.int64)
        self._body_codes = np.array([c for _, c in body], dtype=np.int32)
        self._link_keys = np.array([k for k, _ in link], dtype=np.int64)
        self._link_codes = np.array([c for _, c in link], dtype=np.int32)

    @property
    def needs_link_segmentation(self) -> bool:
        return len(self._link_keys) > 0

    @staticmethod
    def _lookup(keys: np.ndarray, codes: np.ndarray, values: np.ndarray, default: int) -> np.ndarray:
        if not len(keys):
            return np.full(values.shape, default, dtype=np.int32)
        pos = np.clip(np.searchsorted(keys, values), 0, len(keys) - 1)
        return np.where(keys[pos] == values, codes[pos], default).astype(np.int32)

    def embed(self, frame: Frame) -> PixelEmbedding:
        """Category code of every pixel (codes into the category-name codebook)."""
        if self.codebook is None:
            raise EmbedderError("semantic embedder: call prepare(scene.categories) before embed(frame)")
        seg = frame.segmentation.astype(np.int64)
        other = self.names.index(OTHER)
        uid = np.where(seg >= 0, seg & SEG_UID_MASK, -1)
        codes = self._lookup(self._body_keys, self._body_codes, uid, other)
        if len(self._link_keys):
            by_link = self._lookup(self._link_keys, self._link_codes, seg, -1)
            codes = np.where(by_link >= 0, by_link, codes)
        codes[seg < 0] = -1
        return PixelEmbedding(codes=codes, codebook=self.codebook)

    def embed_text(self, texts: Sequence[str]) -> np.ndarray:
        """Text embeddings with the same text encoder as the category names."""
        return encode_texts(list(texts), self.text_encoder)

    def spec(self) -> dict[str, Any]:
        out: dict[str, Any] = {"name": "semantic", "text_encoder": self.text_encoder}
        if self.vocabulary_path is not None:
            out["vocabulary"] = self.vocabulary_path
        return out

    def info(self) -> dict[str, Any]:
        return {"oracle": True, "reads": "the simulator's segmentation (ground truth)"}


@MAP_EMBEDDERS.register("clip-dense")
class ClipDenseEmbedder(PixelEmbedder):
    """MaskCLIP-style dense open_clip ResNet features, upsampled to the frame."""

    def __init__(
        self,
        model_name: str = "RN50",
        pretrained: str | None = "openai",
        input_size: tuple[int, int] = (224, 288),
        device: str | None = None,
    ) -> None:
        import torch

        from lovmm.models.weights import CHECKPOINT_SUFFIXES, create_open_clip, load_into, read_state_dict

        self.model_name = model_name
        self.pretrained = pretrained
        self.input_size = (int(input_size[0]), int(input_size[1]))
        if self.input_size[0] % 32 or self.input_size[1] % 32:
            raise EmbedderError(f"clip-dense: input_size must be multiples of 32 (the trunk's stride), got {input_size}")
        self.device = torch.device(device) if device else torch.device("cpu")
        what = "map embedder 'clip-dense'"
        if isinstance(pretrained, str) and (pretrained.endswith(CHECKPOINT_SUFFIXES) or os.sep in pretrained):
            # a checkpoint path: both towers are needed (image for the map, text for queries)
            import open_clip

            state = read_state_dict(pretrained)  # fails fast on a missing file, before building the model
            model = open_clip.create_model(model_name, pretrained=None, force_quick_gelu=True)
            load_into(model, state, f"{what}: checkpoint {pretrained}", f"open_clip {model_name}")
        else:
            model = create_open_clip(model_name, pretrained, what, "visual")
        visual = model.visual
        if not hasattr(visual, "attnpool") or not hasattr(visual, "layer4"):
            raise EmbedderError(
                f"clip-dense: open_clip model '{model_name}' has no ResNet trunk with an attention pool; "
                "use a ResNet CLIP such as RN50, RN101 or RN50x4"
            )
        self.model = model.to(self.device).eval()
        self.dim = int(visual.attnpool.c_proj.out_features)
        import open_clip

        self.tokenizer = open_clip.get_tokenizer(model_name)
        mean = getattr(visual, "image_mean", None) or (0.48145466, 0.4578275, 0.40821073)
        std = getattr(visual, "image_std", None) or (0.26862954, 0.26130258, 0.27577711)
        self._mean = torch.tensor(mean, device=self.device).view(1, 3, 1, 1)
        self._std = torch.tensor(std, device=self.device).view(1, 3, 1, 1)

    def _trunk(self, x):
        v = self.model.visual
        x = v.act1(v.bn1(v.conv1(x)))
        x = v.act2(v.bn2(v.conv2(x)))
        x = v.act3(v.bn3(v.conv3(x)))
        x = v.avgpool(x)
        return v.layer4(v.layer3(v.layer2(v.layer1(x))))

    def embed(self, frame: Frame) -> PixelEmbedding:
        """(h, w, dim) dense CLIP features of the frame's colour image, at the frame's resolution."""
        import torch
        import torch.nn.functional as F

        with torch.no_grad():
            img = torch.from_numpy(np.ascontiguousarray(frame.rgb)).to(self.device).permute(2, 0, 1)[None].float() / 255
            img = F.interpolate(img, size=self.input_size, mode="bilinear", align_corners=False)
            img = (img - self._mean) / self._std
            feat = self._trunk(img.to(next(self.model.parameters()).dtype))  # (1, 2048, h, w)
            pool = self.model.visual.attnpool
            tokens = feat.flatten(2).transpose(1, 2)  # (1, hw, 2048)
            # value projection then output projection, per location (no attention mixing)
            dense = pool.c_proj(pool.v_proj(tokens))
            h, w = feat.shape[-2:]
            dense = dense.transpose(1, 2).reshape(1, -1, h, w)
            dense = F.interpolate(dense, size=frame.rgb.shape[:2], mode="bilinear", align_corners=False)
            dense = F.normalize(dense, dim=1)
        return PixelEmbedding(dense=dense[0].permute(1, 2, 0).float().cpu().numpy())

    def embed_text(self, texts: Sequence[str]) -> np.ndarray:
        """CLIP text-tower embeddings of ``texts`` (prompted as 'a photo of a ...')."""
        import torch

        with torch.no_grad():
            tokens = self.tokenizer([f"a photo of a {t}." for t in texts]).to(self.device)
            emb = self.model.encode_text(tokens, normalize=True)
        return emb.float().cpu().numpy()

    def spec(self) -> dict[str, Any]:
        return {
            "name": "clip-dense",
            "model_name": self.model_name,
            "pretrained": self.pretrained,
            "input_size": list(self.input_size),
        }
