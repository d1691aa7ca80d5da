"""Getting a model to act with: a trained one from a Lightning checkpoint (no pickle:
``weights_only=True``) or an untrained one from the configs of a ``lovmm fit`` run.

Either way the model is one :class:`~lovmm.models.modules.LOVMMModule` whose ``act()`` takes the
simulator's observations at any integer multiple of its ``image_shape`` (see
:mod:`lovmm.data.resolution`): nothing wraps it.
"""

from __future__ import annotations

import inspect
import io
import os
from pathlib import Path
from typing import Any

import torch

from lovmm.config import ConfigError, merge_configs
from lovmm.models.checkpoints import CheckpointMismatchError, restore_frozen
from lovmm.models.modules import LOVMMModule, compare_state_dicts
from lovmm.models.precision import check_precision
from lovmm.models.weights import weights_from_checkpoint


def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """A Lightning checkpoint as a dict, read with ``torch.load(weights_only=True)``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} does not exist; give the .ckpt a `lovmm fit` run wrote")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - unreadable or pickled-object checkpoints: one line, no traceback
        raise CheckpointMismatchError(
            f"cannot read checkpoint {path} ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}); "
            "it must be a Lightning checkpoint saved by lovmm (tensors and plain values only)"
        ) from None
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt:
        raise CheckpointMismatchError(f"{path} is not a Lightning checkpoint (it has no 'state_dict')")
    return ckpt


def _empty_module(ckpt: dict[str, Any], ckpt_path: str | os.PathLike) -> LOVMMModule:
    """The LOVMMModule a checkpoint's hyper-parameters describe, built without weights (one
    CheckpointMismatchError line for a checkpoint another module wrote)."""
    module = ckpt.get("lovmm_module", "LOVMMModule")
    if module != "LOVMMModule":
        raise CheckpointMismatchError(
            f"{ckpt_path} is not a LOVMMModule checkpoint (it was saved by {module}); "
            f"load it with lovmm.models.{module}.load_from_checkpoint or train the agent (LOVMMModule)"
        )
    hparams = dict(ckpt.get("hyper_parameters") or {})
    accepted = set(inspect.signature(LOVMMModule.__init__).parameters) - {"self"}
    foreign = sorted(k for k in hparams if k not in accepted and not k.startswith("_"))
    if "stream" not in hparams or foreign:
        what = f"hyper-parameters {', '.join(foreign)}" if foreign else "no 'stream' hyper-parameter"
        raise CheckpointMismatchError(
            f"{ckpt_path} is not a LOVMMModule checkpoint ({what}); load it with the module that wrote it"
        )
    kwargs = {k: v for k, v in hparams.items() if k in accepted}
    # every weight, pretrained trunks included, is in the checkpoint (except an installed frozen text
    # encoder's, which the model builds itself and restore_frozen checks): build empty, then load
    with weights_from_checkpoint():
        return LOVMMModule(**kwargs)


def slim_checkpoint(ckpt_path: str | os.PathLike) -> tuple[int, int, list[str]]:
    """Rewrite a checkpoint saved before checkpoints left out installed frozen weights, without them.

    Each installed frozen part (the MiniLM text encoder) whose weights in the checkpoint are exactly
    the installed package's (sha256 over names, dtypes, shapes and bytes) is dropped and recorded
    under ``FROZEN_KEY``, as ``lovmm fit`` now saves; a part holding other weights is kept whole, so
    nothing is lost. The file is replaced through a temporary file (never half-written).
    Returns (bytes before, bytes after, the parts left out); a checkpoint with nothing to leave out
    (already slim, or no installed part) is not rewritten.
    """
    from lovmm.core.atomic import atomic_write_bytes
    from lovmm.models.checkpoints import FROZEN_KEY, leave_out_frozen

    path = Path(ckpt_path)
    before = path.stat().st_size if path.is_file() else 0
    ckpt = read_checkpoint(path)
    model = _empty_module(ckpt, path)
    if ckpt.get(FROZEN_KEY):
        return before, before, []  # already saved without them
    leave_out_frozen(model, ckpt, only_installed_copies=True)
    parts = sorted(ckpt.get(FROZEN_KEY) or {})
    if not parts:
        return before, before, []
    buf = io.BytesIO()
    torch.save(ckpt, buf)
    atomic_write_bytes(path, buf.getvalue())
    return before, path.stat().st_size, parts


def load_agent(
    ckpt_path: str | os.PathLike, map_location: str | torch.device = "cpu", precision: str | None = None
) -> LOVMMModule:
    """Rebuild the LOVMMModule a checkpoint was trained as and load its weights (eval mode).

    ``precision``: ``"32"``, ``"bf16-mixed"`` or ``"auto"`` for act() (see
    ``LOVMMModule.act_precision``); None keeps the model's own ``precision`` hyper-parameter.
    """
    if precision is not None:
        check_precision(precision)
    ckpt = read_checkpoint(ckpt_path)
    model = _empty_module(ckpt, ckpt_path)
    restore_frozen(model, ckpt, str(ckpt_path))
    sd = ckpt["state_dict"]
    compare_state_dicts(
        model.state_dict(), sd, str(ckpt_path), "its hyper-parameters do not match its weights (was it edited?)"
    )
    model.load_state_dict(sd, strict=True)
    if precision is not None:
        model.act_precision = precision
    return model.to(map_location).eval()


def model_from_configs(configs: list[str | os.PathLike]) -> LOVMMModule:
    """The untrained model of a ``lovmm fit`` config: the ``model:`` section of the configs merged in order.

    The merge is the one ``lovmm fit`` does (:func:`lovmm.config.merge_configs`), so
    ``model_from_configs(["configs/tiny.yaml", "configs/plugins/timm_spatial.yaml"])`` is the model
    ``lovmm fit --config configs/tiny.yaml --config configs/plugins/timm_spatial.yaml`` trains.
    """
    names = ", ".join(str(c) for c in configs) or "(none)"
    model_cfg = merge_configs(list(configs)).get("model")
    if not isinstance(model_cfg, dict):
        raise ConfigError(f"config(s) {names} have no 'model' section; give the config(s) of a `lovmm fit` run")
    accepted = set(inspect.signature(LOVMMModule.__init__).parameters) - {"self"}
    unknown = sorted(set(model_cfg) - accepted)
    if unknown:
        raise ConfigError(
            f"the model section of {names} has unknown key(s) {', '.join(unknown)}; LOVMMModule takes {', '.join(sorted(accepted))}"
        )
    if "stream" not in model_cfg:
        raise ConfigError(f"the model section of {names} has no 'stream' (the plugin specs); see configs/tiny.yaml")
    return LOVMMModule(**model_cfg)
