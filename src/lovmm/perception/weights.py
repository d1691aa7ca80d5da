"""Saving and loading the pixel embedder's weights: a safetensors file, or a ``lovmm fit`` checkpoint.

The safetensors file holds the network's tensors (``text_basis`` included) and, in its string
metadata, a JSON ``lovmm`` entry: the architecture (``dim``, ``widths``, ``text_dim``), the text
encoder, the training labels and how the weights were made (command, data seed, steps). The
package ships one (``SHIPPED_WEIGHTS``); ``lovmm map export-embedder CKPT --out FILE`` writes one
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

from lovmm.perception.model import PixelEmbedderNet

SHIPPED_NAME = "lseg_tiny.safetensors"
FORMAT = "lovmm-pixel-embedder"


class EmbedderWeightsError(ValueError):
    """A weights file that is missing, unreadable or not a pixel embedder's."""


def shipped_weights() -> Path:
    """The path of the weights shipped in the package (``lovmm/perception/weights/lseg_tiny.safetensors``)."""
    return Path(str(resources.files("lovmm.perception").joinpath("weights", SHIPPED_NAME)))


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

    from lovmm.data.episode import atomic_write_bytes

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
    return (f"frames of tasks {','.join(letters)} ({', '.join(scenes)}): {data.get('train_seeds')} train seeds x "
            f"{data.get('frames_per_episode')} frames per task, data seed {data.get('seed')}, recolor "
            f"{data.get('recolor')}, {data.get('extra_furniture')} extra furniture pieces per episode")


def load_weights(path: str | os.PathLike | None = None) -> tuple[PixelEmbedderNet, dict[str, Any]]:
    """The network (eval mode, CPU) and its metadata from ``path`` (default: the shipped weights)."""
    path = Path(path) if path is not None else shipped_weights()
    if not path.is_file():
        hint = ("the shipped weights are missing from this install; reinstall lovmm" if path == shipped_weights()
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
