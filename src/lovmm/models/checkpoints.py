"""Finding a training run's checkpoints and reading what a checkpoint says about itself.

Every tool that looks for a run's checkpoint (the experiment protocol, the quickstart, selection)
calls :func:`find_checkpoint`; every tool that asks which method a checkpoint is reads
:func:`checkpoint_identity`, which ``lovmm fit`` stores in the checkpoint (``--method``), so
nothing guesses a method from a config's shape.

A checkpoint leaves out the weights of frozen parts that an installed package provides (the
MiniLM text encoder: 91 MB of a 97 MB checkpoint of the tiny config): :func:`leave_out_frozen`
drops them when a module saves and records their source and sha256 under :data:`FROZEN_KEY`;
:func:`restore_frozen` puts the module's own copy back when it loads, after checking that it is
the same weights (else one :class:`CheckpointMismatchError` line). Checkpoints saved before this
carry every weight and load as they are.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Literal

from lovmm.errors import LovmmError

Which = Literal["last", "best", "newest"]
IDENTITY_KEY = "lovmm_run"  # the checkpoint entry ``lovmm fit`` writes: {"method", "config"}
FROZEN_KEY = "lovmm_frozen_weights"  # {prefix: {"source", "sha256", "tensors"}}: weights left out of state_dict


class CheckpointMismatchError(LovmmError, ValueError):
    """A checkpoint whose weights belong to another architecture than the model's."""


def tensors_digest(state_dict: Mapping[str, Any]) -> str:
    """sha256 over the names, dtypes, shapes and bytes of a state dict's tensors, in name order."""
    import torch

    h = hashlib.sha256()
    for name in sorted(state_dict):
        t = state_dict[name].detach().cpu().contiguous()
        h.update(f"{name}:{t.dtype}:{tuple(t.shape)}".encode())
        if t.numel():
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def installed_parts(module: Any) -> Iterator[tuple[str, Any, dict[str, str]]]:
    """(prefix, submodule, {"source", "sha256"}) of each part whose weights an installed package gives
    (a submodule whose ``installed_weights()`` is not None); a part inside another is not listed again."""
    taken: list[str] = []
    for name, sub in module.named_modules():
        if not name or any(name == t or name.startswith(t + ".") for t in taken):
            continue
        info = getattr(sub, "installed_weights", None)
        info = info() if callable(info) else None
        if info:
            taken.append(name)
            yield name, sub, info


def leave_out_frozen(module: Any, checkpoint: dict[str, Any], only_installed_copies: bool = False) -> None:
    """Drop from ``checkpoint["state_dict"]`` the weights of ``module``'s installed frozen parts and
    record what they were (source, sha256, tensor count) under ``checkpoint[FROZEN_KEY]``.

    ``only_installed_copies``: drop a part only when the checkpoint's weights of it are exactly the
    installed package's (sha256), for a checkpoint not saved by ``module`` itself (slimming)."""
    sd = checkpoint.get("state_dict")
    if not isinstance(sd, dict):
        return
    left: dict[str, Any] = {}
    for prefix, _, info in installed_parts(module):
        keys = [k for k in sd if k.startswith(prefix + ".")]
        if keys and only_installed_copies and tensors_digest({k[len(prefix) + 1 :]: sd[k] for k in keys}) != info["sha256"]:
            continue  # trained or other weights: they stay in the checkpoint
        if keys:
            for k in keys:
                del sd[k]
            left[prefix] = {"source": str(info["source"]), "sha256": str(info["sha256"]), "tensors": len(keys)}
    if left:
        checkpoint[FROZEN_KEY] = left


def restore_frozen(module: Any, checkpoint: dict[str, Any], source: str) -> None:
    """Put the weights a checkpoint left out (``FROZEN_KEY``) back into its ``state_dict`` from
    ``module``'s own installed copy, after checking the sha256 (one CheckpointMismatchError line if
    the part is absent or holds other weights). Nothing to do for a checkpoint with every weight."""
    left = checkpoint.get(FROZEN_KEY)
    sd = checkpoint.get("state_dict")
    if not left or not isinstance(sd, dict):
        return
    parts = {prefix: (sub, info) for prefix, sub, info in installed_parts(module)}
    for prefix, rec in left.items():
        if prefix not in parts:
            raise CheckpointMismatchError(
                f"{source} left out the frozen weights of '{prefix}' ({rec.get('source')}), which this model "
                f"does not have as an installed part; load it into the architecture it was trained as "
                "(lovmm.models.load_agent rebuilds it from the checkpoint)"
            )
        sub, info = parts[prefix]
        if info["sha256"] != rec.get("sha256"):
            raise CheckpointMismatchError(
                f"{source} was trained with '{prefix}' = {rec.get('source')} (weights sha256 "
                f"{str(rec.get('sha256'))[:12]}), but the installed {info['source']} has other weights "
                f"(sha256 {info['sha256'][:12]}); install the version it was trained with"
            )
        for k, v in sub.state_dict().items():
            sd[f"{prefix}.{k}"] = v
    del checkpoint[FROZEN_KEY]


def _ckpts(folder: Path) -> list[Path]:
    """The regular ``.ckpt`` files under ``folder`` (links such as a selection's ``best.ckpt`` are not runs)."""
    if not folder.is_dir():
        return []
    return [p for p in folder.rglob("*.ckpt") if p.is_file() and not p.is_symlink()]


def find_checkpoint(folder: str | Path, which: Which = "last") -> Path | None:
    """One checkpoint of the run under ``folder`` (None when it has none).

    - ``last``: the newest ``last*.ckpt``, the state training stopped in (to resume from, or to test as ``last``);
      a run that kept no ``last`` gives its newest checkpoint;
    - ``best``: the newest ``best*.ckpt`` (the best validation loss), else the newest checkpoint;
    - ``newest``: the newest checkpoint of any name.
    """
    if which not in ("last", "best", "newest"):
        raise ValueError(f"find_checkpoint: which is one of last, best, newest, got {which!r}")
    ckpts = _ckpts(Path(folder))
    prefix = {"last": "last", "best": "best", "newest": ""}[which]
    pool = [p for p in ckpts if p.name.startswith(prefix)] or ckpts
    return max(pool, key=lambda p: (p.stat().st_mtime, p.name)) if pool else None


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """A checkpoint's dict, loaded without pickle (``weights_only=True``) onto the CPU."""
    import torch

    return torch.load(path, weights_only=True, map_location="cpu")


def checkpoint_identity(ckpt: str | Path | dict[str, Any]) -> dict[str, Any]:
    """``{"method": ..., "config": ...}`` as ``lovmm fit --method`` stored it (empty for a checkpoint without it)."""
    data = ckpt if isinstance(ckpt, dict) else load_checkpoint(ckpt)
    found = data.get(IDENTITY_KEY) if isinstance(data, dict) else None
    return dict(found) if isinstance(found, dict) else {}


def budget_used(ckpt: str | Path | dict[str, Any]) -> tuple[float, int]:
    """(CPU minutes, steps) a checkpoint (a path or its loaded dict) records (``CpuTimeBudget``'s
    state; 0 minutes without one)."""
    data = ckpt if isinstance(ckpt, dict) else load_checkpoint(ckpt)
    used = float(((data.get("callbacks") or {}).get("CpuTimeBudget") or {}).get("used_s", 0.0)) / 60
    return used, int(data.get("global_step", 0))


def budget_cpus(ckpt: str | Path | dict[str, Any]) -> dict[str, float]:
    """CPU minutes of a run per CPU it trained on (``CpuTimeBudget``'s ``attempts``, summed by
    ``cpu_label``; ``"not recorded"`` for a checkpoint saved before lovmm kept them; empty without
    the callback)."""
    data = ckpt if isinstance(ckpt, dict) else load_checkpoint(ckpt)
    state = (data.get("callbacks") or {}).get("CpuTimeBudget") or {}
    attempts = state.get("attempts")
    if not isinstance(attempts, list):
        used = float(state.get("used_s", 0.0))
        return {"not recorded": round(used / 60, 2)} if used > 0 else {}
    out: dict[str, float] = {}
    for a in attempts:
        cpu = str(a.get("cpu") or "not recorded")
        out[cpu] = round(out.get(cpu, 0.0) + float(a.get("cpu_s", 0.0)) / 60, 2)
    return out
