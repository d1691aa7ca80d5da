"""Pretrained weights (SPEC §3): real weights from the local cache or a checkpoint path, never a
silent fallback.

``pretrained`` means, for every encoder that takes it:

* ``"openai"`` (or another open_clip tag such as ``"yfcc15m"``): the file open_clip's pretrained
  config names, read from the local Hugging Face cache (``HF_HUB_CACHE`` / ``HF_HOME``) and never
  downloaded (the lookup does not touch the network).
* a path to a ``.safetensors`` or ``.pt``/``.pth``/``.bin`` state dict of the open_clip model
  (the whole CLIP model, or only its ``visual.*`` / text keys); ``.pt`` files are read with
  ``torch.load(weights_only=True)``.
* ``None``: random initialisation, on purpose; a warning says so in the log.

Anything else, or weights that are not there, raise one :class:`PretrainedWeightsError` line
naming what is missing and how to fix it.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch
from torch import nn

from lovmm.errors import LovmmError

log = logging.getLogger(__name__)

CHECKPOINT_SUFFIXES = (".safetensors", ".pt", ".pth", ".bin", ".ckpt")
_FROM_CHECKPOINT: list[bool] = []


@contextmanager
def weights_from_checkpoint() -> Iterator[None]:
    """Inside: encoders are built empty because a model checkpoint will overwrite every weight."""
    _FROM_CHECKPOINT.append(True)
    try:
        yield
    finally:
        _FROM_CHECKPOINT.pop()


class PretrainedWeightsError(LovmmError, RuntimeError):
    """Asked-for pretrained weights that are missing, unreadable or of the wrong model."""


def read_state_dict(path: str | os.PathLike) -> dict[str, torch.Tensor]:
    """Read a state dict from a .safetensors file or a torch file (weights_only=True)."""
    path = Path(path)
    if not path.is_file():
        raise PretrainedWeightsError(
            f"pretrained checkpoint {path} does not exist; give an existing .safetensors/.pt path, "
            "'openai' for open_clip's cached weights, or pretrained: null for random initialisation"
        )
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            sd = load_file(str(path))
        else:
            sd = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # any unreadable file is one clear line for the user
        raise PretrainedWeightsError(
            f"cannot read pretrained checkpoint {path} ({type(exc).__name__}: {exc}); it must be a "
            "safetensors file or a torch state dict saved without pickled objects"
        ) from None
    if isinstance(sd, dict) and "state_dict" in sd and isinstance(sd["state_dict"], dict):
        sd = sd["state_dict"]
    if not isinstance(sd, dict) or not all(isinstance(v, torch.Tensor) for v in sd.values()):
        raise PretrainedWeightsError(f"pretrained checkpoint {path} is not a state dict of tensors")
    return sd


def _strip_prefix(sd: dict[str, torch.Tensor], prefixes: tuple[str, ...]) -> dict[str, torch.Tensor]:
    for prefix in prefixes:
        if any(k.startswith(prefix) for k in sd):
            return {k[len(prefix) :]: v for k, v in sd.items() if k.startswith(prefix)}
    return sd


def load_into(module: nn.Module, sd: dict[str, torch.Tensor], source: str, what: str) -> None:
    """Load ``sd`` into ``module`` strictly; mismatches raise one PretrainedWeightsError line."""
    own = module.state_dict()
    missing = [k for k in own if k not in sd]
    bad_shape = [k for k in own if k in sd and tuple(sd[k].shape) != tuple(own[k].shape)]
    if missing or bad_shape:
        detail = []
        if missing:
            detail.append(f"{len(missing)} missing key(s) such as '{missing[0]}'")
        if bad_shape:
            k = bad_shape[0]
            detail.append(f"shape mismatch at '{k}': {tuple(sd[k].shape)} vs {tuple(own[k].shape)}")
        raise PretrainedWeightsError(
            f"{source} does not hold {what} weights ({'; '.join(detail)}); give a checkpoint of "
            "that model or pretrained: null for random initialisation"
        )
    module.load_state_dict({k: sd[k] for k in own}, strict=True)


def create_open_clip(model_name: str, pretrained: str | None, what: str, tower: str) -> nn.Module:
    """An open_clip model whose ``tower`` ('visual' or 'text') has the weights ``pretrained`` asks for."""
    import open_clip

    if _FROM_CHECKPOINT:
        log.info("%s: %s %s weights come from the model checkpoint", what, model_name, tower)
        return _quiet_create(open_clip, model_name, None, quick_gelu=pretrained is not None)
    if pretrained is None:
        log.warning(
            "%s: pretrained is null, so the %s %s weights are RANDOMLY INITIALISED (not CLIP's); "
            "set pretrained: openai or a checkpoint path for real weights",
            what,
            model_name,
            tower,
        )
        return _quiet_create(open_clip, model_name, None)
    if not isinstance(pretrained, str):
        raise PretrainedWeightsError(
            f"{what}: pretrained must be 'openai', a checkpoint path or null, not {pretrained!r}"
        )
    if pretrained.endswith(CHECKPOINT_SUFFIXES) or os.sep in pretrained or Path(pretrained).is_file():
        model = _quiet_create(open_clip, model_name, None, quick_gelu=True)
        sd = read_state_dict(pretrained)
        source = f"{what}: checkpoint {pretrained}"
        if tower == "visual":
            # a whole CLIP state dict, or one of the image tower alone
            sub = _strip_prefix(sd, ("visual.",))
            load_into(model.visual, sub, source, f"open_clip {model_name} image tower")
        else:
            text = {k: v for k, v in model.state_dict().items() if not k.startswith("visual.")}
            missing = [k for k in text if k not in sd]
            if missing:
                raise PretrainedWeightsError(
                    f"{source} lacks {len(missing)} open_clip {model_name} text-tower key(s) such as "
                    f"'{missing[0]}'; give a full open_clip {model_name} state dict"
                )
            load_into(model, {**model.state_dict(), **{k: sd[k] for k in text}}, source, f"open_clip {model_name}")
        log.info("%s: loaded %s %s weights from %s", what, model_name, tower, pretrained)
        return model
    tags = open_clip.list_pretrained_tags_by_model(model_name)
    if pretrained not in tags:
        raise PretrainedWeightsError(
            f"{what}: unknown pretrained '{pretrained}' for open_clip {model_name}; use one of "
            f"{', '.join(tags)}, a checkpoint path, or null for random initialisation"
        )
    cfg = open_clip.get_pretrained_cfg(model_name, pretrained)
    repo = (cfg.get("hf_hub") or "").strip("/")
    cached = find_cached_hf_file(repo) if repo else None
    if cached is None:
        where = f"Hugging Face repo {repo}" if repo else f"URL {cfg.get('url') or '?'}"
        hub = _hf_hub_cache()
        raise PretrainedWeightsError(
            f"{what}: open_clip {model_name} '{pretrained}' weights are not in the local cache {hub} "
            f"({where}); put them there (`huggingface-cli download {repo or '...'}` on a machine with internet, "
            "then copy the cache folder), give a checkpoint path in pretrained:, "
            "or set pretrained: null for random initialisation"
        )
    model = _quiet_create(open_clip, model_name, None, quick_gelu=bool(cfg.get("quick_gelu", False)))
    load_into(model, read_state_dict(cached), f"{what}: cached file {cached}", f"open_clip {model_name}")
    log.info("%s: loaded open_clip %s '%s' weights from the local cache (%s)", what, model_name, pretrained, cached)
    return model


# open_clip's file names in a Hugging Face repo, preferred first
HF_WEIGHT_FILES = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")


def _hf_hub_cache() -> Path:
    """The Hugging Face hub cache folder, read from the environment at call time."""
    if os.environ.get("HF_HUB_CACHE"):
        return Path(os.environ["HF_HUB_CACHE"])
    home = os.environ.get("HF_HOME") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "huggingface"
    )
    return Path(home) / "hub"


def find_cached_hf_file(repo_id: str) -> Path | None:
    """The locally cached open_clip weight file of ``repo_id`` (no network access), or None."""
    from huggingface_hub import try_to_load_from_cache

    for fname in HF_WEIGHT_FILES:
        found = try_to_load_from_cache(repo_id, fname, cache_dir=str(_hf_hub_cache()))
        if isinstance(found, str) and os.path.isfile(found):
            return Path(found)
    return None


def _quiet_create(open_clip, model_name: str, pretrained: str | None, quick_gelu: bool = False) -> nn.Module:
    """open_clip.create_model without its 'initialized randomly' log line (we log our own)."""
    oc_log = logging.getLogger("root")
    level = oc_log.level
    oc_log.setLevel(logging.ERROR)
    try:
        # on torch's default device, so that a model built under ``with torch.device("meta")``
        # (parameter counts without memory) stays there
        return open_clip.create_model(
            model_name, pretrained=pretrained, force_quick_gelu=quick_gelu, require_pretrained=pretrained is not None,
            device=torch.get_default_device(),
        )
    finally:
        oc_log.setLevel(level)
