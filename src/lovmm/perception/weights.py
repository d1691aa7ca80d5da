"""Saving and loading the pixel embedder's weights: a safetensors file, or a ``lovmm fit`` checkpoint.

The safetensors file holds the network's tensors (``text_basis`` included) and, in its string
metadata, a JSON ``lovmm`` entry: the architecture (``dim``, ``widths``, ``text_dim``), the text
encoder, the training labels (``trained_labels``; ``withheld_labels``: names withheld from them)
and how the weights were made (command, data seed, steps). The package ships two (``SHIPPED``):
``lseg-tiny`` (``lseg_tiny.safetensors``) and ``lseg-tiny-withheld`` (``lseg_tiny_withheld.safetensors``,
the same training with the unseen scenes' own fixtures and containers withheld from its labels).
Beside each lies a JSON card (``lseg_tiny.json``...; ``shipped_card``) naming its training label
categories (``trained_categories``), the withheld ones, the file's digest and the command that
made it, so a report can name them. ``lovmm map export-embedder CKPT --out FILE`` writes weights
from a checkpoint. A Lightning checkpoint (``.ckpt``) of ``PixelEmbedderModule`` loads too, read
with ``torch.load(weights_only=True)``. Anything else is one ``EmbedderWeightsError`` line.
"""

from __future__ import annotations

import hashlib
import json
import os
from importlib import resources
from pathlib import Path
from typing import Any

import torch

from lovmm.errors import LovmmError
from lovmm.perception.model import PixelEmbedderNet

SHIPPED_NAME = "lseg_tiny.safetensors"
# map-embedder name -> the weights file shipped for it in lovmm/perception/weights/ (its card: the .json beside it)
SHIPPED: dict[str, str] = {"lseg-tiny": SHIPPED_NAME, "lseg-tiny-withheld": "lseg_tiny_withheld.safetensors"}
FORMAT = "lovmm-pixel-embedder"


class EmbedderWeightsError(LovmmError, ValueError):
    """A weights file that is missing, unreadable or not a pixel embedder's."""


def shipped_weights(name: str = "lseg-tiny") -> Path:
    """The path of the weights shipped for map embedder ``name`` (default ``lovmm/perception/weights/lseg_tiny.safetensors``)."""
    if name not in SHIPPED:
        raise EmbedderWeightsError(f"no weights are shipped for '{name}'; shipped: {', '.join(SHIPPED)}")
    return Path(str(resources.files("lovmm.perception").joinpath("weights", SHIPPED[name])))


def shipped_card(name: str = "lseg-tiny") -> dict[str, Any]:
    """The JSON card beside the weights shipped for ``name``: ``trained_categories``, ``withheld_categories``,
    ``sha256`` (``file_digest``), ``command``, ``steps``, ``trained_on``."""
    path = shipped_weights(name).with_suffix(".json")
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise EmbedderWeightsError(f"cannot read the card {path} of the shipped '{name}' weights: {exc}") from None


def weights_card(name: str, path: str | os.PathLike, info: dict[str, Any], command: str) -> dict[str, Any]:
    """The card of a shipped weights file (``shipped_card``) from its metadata (``load_weights``)."""
    trained = list(info.get("trained_labels") or [])
    return {"embedder": name, "file": Path(path).name, "sha256": file_digest(path), "command": command,
            "steps": info.get("steps"), "trained_on": info.get("trained_on"),
            "trained_categories": trained, "withheld_categories": list(info.get("withheld_labels") or []),
            "labels": "trained_categories: the vocabulary names that had labelled pixels in the training frames "
                      "(the only logits the loss had); withheld_categories: names whose pixels were ignored and "
                      "that no training frame's extra furniture showed"}


def file_digest(path: str | os.PathLike) -> str:
    """The first 16 hex digits of a file's SHA-256 (recorded with maps and results)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()[:16]


def save_weights(net: PixelEmbedderNet, path: str | os.PathLike, info: dict[str, Any]) -> Path:
    """Write ``net``'s tensors (float32) and ``info`` to a safetensors file, atomically."""
    from safetensors.torch import save

    from lovmm.core.atomic import atomic_write_bytes

    meta = {"format": FORMAT, "dim": net.dim, "widths": list(net.widths), "text_dim": net.text_dim, **info}
    tensors = {k: (v.detach().float() if v.is_floating_point() else v.detach()).contiguous().cpu()
               for k, v in net.state_dict().items()}
    path = Path(path)
    atomic_write_bytes(path, save(tensors, metadata={"lovmm": json.dumps(meta, sort_keys=True)}))
    return path


def _from_safetensors(path: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), framework="pt") as fh:
            meta = fh.metadata() or {}
            tensors = {k: fh.get_tensor(k) for k in fh.keys()}  # noqa: SIM118 - safe_open has no iterator
    except (SafetensorError, OSError, ValueError, RuntimeError) as exc:
        raise EmbedderWeightsError(f"cannot read pixel-embedder weights {path}: {' '.join(str(exc).split())[:200]}") from None
    try:
        info = json.loads(meta["lovmm"])
    except (KeyError, json.JSONDecodeError):
        raise EmbedderWeightsError(f"{path} is a safetensors file without lovmm pixel-embedder metadata") from None
    if info.get("format") != FORMAT:
        raise EmbedderWeightsError(f"{path} is not a lovmm pixel embedder (format {info.get('format')!r})")
    return tensors, info


def _from_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any unreadable file is one line
        raise EmbedderWeightsError(f"cannot read checkpoint {path} ({type(exc).__name__}); give a .ckpt `lovmm fit` wrote "
                                   "or a .safetensors file") from None
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt:
        raise EmbedderWeightsError(f"{path} is not a Lightning checkpoint (it has no 'state_dict')")
    state = {k[len("net."):]: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
    hp = dict(ckpt.get("hyper_parameters") or {})
    if not state or "text_basis" not in state:
        raise EmbedderWeightsError(f"checkpoint {path} is not of a pixel embedder (no 'net.text_basis'); "
                                   "train one with `lovmm fit --config configs/perception/lseg_tiny.yaml`")
    basis = state["text_basis"]
    data = {k: v for k, v in dict(ckpt.get("datamodule_hyper_parameters") or {}).items() if not k.startswith("_")}
    info = {"format": FORMAT, "dim": int(basis.shape[1]), "text_dim": int(basis.shape[0]),
            "widths": list(hp.get("widths") or (24, 48, 64, 96)), "text_encoder": hp.get("text_encoder", "minilm"),
            "labels": list(ckpt.get("lovmm_labels") or []), "trained_labels": list(ckpt.get("lovmm_trained_labels") or []),
            "withheld_labels": list(ckpt.get("lovmm_withheld_labels") or data.get("withheld") or []),
            "steps": int(ckpt.get("global_step", 0)), "model": {k: v for k, v in hp.items() if not k.startswith("_")},
            "data": data, "trained_on": _trained_on(data), "source": str(path)}
    return state, info


def _trained_on(data: dict[str, Any]) -> str:
    """Which frames trained the weights, in words (from the DataModule's hyper-parameters)."""
    if not data:
        return "unknown (the checkpoint has no DataModule hyper-parameters)"
    from lovmm.task_table import BY_NAME

    tasks = data.get("tasks") or [t.name for t in BY_NAME.values() if t.seen]
    letters = sorted({BY_NAME[t].letter for t in tasks if t in BY_NAME})
    scenes = sorted({BY_NAME[t].scene for t in tasks if t in BY_NAME})
    withheld = list(data.get("withheld") or [])
    return (f"frames of tasks {','.join(letters)} ({', '.join(scenes)}): {data.get('train_seeds')} train seeds x "
            f"{data.get('frames_per_episode')} frames per task, data seed {data.get('seed')}, recolor "
            f"{data.get('recolor')}, {data.get('extra_furniture')} extra furniture pieces per episode"
            + (f"; withheld from the labels (pixels ignored, no extra furniture of them): {', '.join(withheld)}"
               if withheld else ""))


def load_weights(path: str | os.PathLike | None = None) -> tuple[PixelEmbedderNet, dict[str, Any]]:
    """The network (eval mode, CPU) and its metadata from ``path`` (default: the shipped lseg-tiny weights)."""
    path = Path(path) if path is not None else shipped_weights()
    if not path.is_file():
        hint = ("the shipped weights are missing from this install; reinstall lovmm"
                if path in [shipped_weights(n) for n in SHIPPED]
                else "give a .safetensors file (`lovmm map export-embedder`) or a .ckpt `lovmm fit` wrote")
        raise EmbedderWeightsError(f"pixel-embedder weights {path} do not exist; {hint}")
    state, info = _from_checkpoint(path) if path.suffix == ".ckpt" else _from_safetensors(path)
    try:
        net = PixelEmbedderNet(int(info["dim"]), tuple(info["widths"]), int(info["text_dim"]))
        net.load_state_dict(state, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        first = " ".join(str(exc).split())[:200]
        raise EmbedderWeightsError(f"pixel-embedder weights {path} do not fit the network they describe: {first}") from None
    info["path"] = str(path)
    return net.eval(), info
