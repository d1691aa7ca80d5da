"""Finding a training run's checkpoints and reading what a checkpoint says about itself.

Every tool that looks for a run's checkpoint (the experiment protocol, the quickstart, selection)
calls :func:`find_checkpoint`; every tool that asks which method a checkpoint is reads
:func:`checkpoint_identity`, which ``lovmm fit`` stores in the checkpoint (``--method``), so
nothing guesses a method from a config's shape.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

Which = Literal["last", "best", "newest"]
IDENTITY_KEY = "lovmm_run"  # the checkpoint entry ``lovmm fit`` writes: {"method", "config"}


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
