"""Training callbacks.

``CpuTimeBudget`` stops ``lovmm fit`` once the run has used a given amount of CPU time. On a
shared machine a wall-clock budget (``trainer.max_time``) gives a run that shares its core less
compute than one that does not; CPU seconds are what "the same budget per run" means there::

    lovmm fit --config configs/tiny.yaml \\
        --trainer.callbacks+=lovmm.models.callbacks.CpuTimeBudget --trainer.callbacks.minutes=12

The CPU time is the process's own (``time.process_time``: every thread of this process, user and
system; data-loader worker processes are not counted, ``num_workers: 0`` is the default). It is
stored in the checkpoint, so a run resumed from its ``last.ckpt`` goes on counting from where it
stopped. So is the CPU each attempt ran on (``attempts``: its ``cpu_label``, the step it started
from and the CPU seconds it used): a CPU minute buys different work on different CPU models, and a
run resumed in another session may have trained on two.
"""

from __future__ import annotations

import time
from typing import Any

from lightning.pytorch.callbacks import Callback, ModelCheckpoint


class CpuTimeBudget(Callback):
    """Stop training after ``minutes`` of this process's CPU time (kept across a resume)."""

    def __init__(self, minutes: float) -> None:
        if not minutes > 0:
            raise ValueError(f"CpuTimeBudget: minutes must be > 0, got {minutes!r}")
        self.minutes = float(minutes)
        self.used_s = 0.0  # CPU seconds of earlier (interrupted) runs, from the checkpoint
        self.attempts: list[dict[str, Any]] = []  # earlier attempts: {"cpu", "from_step", "cpu_s"}
        self._start: float | None = None
        self._from_step = 0

    @property
    def state_key(self) -> str:
        return "CpuTimeBudget"

    def elapsed(self) -> float:
        """CPU seconds this run has used so far, resumed runs included."""
        return self.used_s + (time.process_time() - self._start if self._start is not None else 0.0)

    def on_train_start(self, trainer: Any, pl_module: Any) -> None:
        self._start = time.process_time()
        self._from_step = int(trainer.global_step)

    def on_train_batch_end(self, trainer: Any, pl_module: Any, outputs: Any, batch: Any, batch_idx: int) -> None:
        if self.elapsed() >= self.minutes * 60.0 and not trainer.should_stop:
            trainer.should_stop = True
            pl_module.print(
                f"CpuTimeBudget: stopping at step {trainer.global_step}: {self.elapsed() / 60:.2f} of "
                f"{self.minutes:g} CPU minutes used"
            )

    def on_train_end(self, trainer: Any, pl_module: Any) -> None:
        """A run stopped between checkpoints (this budget, ``max_time``) saves its final state as ``last.ckpt``.

        Lightning's ``ModelCheckpoint(save_last=True)`` with ``every_n_train_steps`` keeps the last
        *interval* checkpoint as ``last.ckpt``: the steps after it would be lost (a 10 CPU-minute run
        stopped at step 1788 left its step-1500 state), and a resume would train them again.
        """
        if not trainer.should_stop:
            return  # (trainer.save_checkpoint runs on every rank; the strategy writes once)
        import os

        for cb in trainer.checkpoint_callbacks:
            if isinstance(cb, FinalLastCheckpoint):
                continue  # it saves the final state itself (after this callback: checkpoints run last)
            if getattr(cb, "save_last", False) and cb.dirpath:
                trainer.save_checkpoint(os.path.join(cb.dirpath, cb.CHECKPOINT_NAME_LAST + cb.FILE_EXTENSION))

    def state_dict(self) -> dict[str, Any]:
        from lovmm.models.precision import cpu_label

        now = [] if self._start is None else [
            {"cpu": cpu_label(), "from_step": self._from_step, "cpu_s": round(time.process_time() - self._start, 2)}]
        return {"used_s": self.elapsed(), "minutes": self.minutes, "attempts": [*self.attempts, *now]}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.used_s = float(state_dict.get("used_s", 0.0))
        attempts = state_dict.get("attempts")
        if isinstance(attempts, list):
            self.attempts = [dict(a) for a in attempts if isinstance(a, dict)]
        elif self.used_s > 0:  # a checkpoint from before attempts were kept: its CPU is not known
            self.attempts = [{"cpu": None, "from_step": 0, "cpu_s": round(self.used_s, 2)}]


class FinalLastCheckpoint(ModelCheckpoint):
    """``ModelCheckpoint`` whose ``last.ckpt`` is the state training ended in, however it ended.

    Lightning's own saves ``last`` at train end only when no ``last`` was saved before: a run with
    ``every_n_train_steps=500`` that ``max_time`` (or any callback) stopped at step 1788 kept its
    step-1500 state as ``last.ckpt``, and a resume trained 288 steps again. ``lovmm fit``'s
    ``checkpoint`` is this class.
    """

    def on_train_end(self, trainer: Any, pl_module: Any) -> None:
        saved_at = getattr(self, "_last_global_step_saved", None)
        if self.save_last and self.dirpath and trainer.global_step > 0 and saved_at != trainer.global_step:
            self._save_last_checkpoint(trainer, self._monitor_candidates(trainer))
            return
        super().on_train_end(trainer, pl_module)


__all__ = ["CpuTimeBudget", "FinalLastCheckpoint"]


class RunIdentity(Callback):
    """Stores which method a run is and its resolved config in every checkpoint it saves.

    ``checkpoint["lovmm_run"] = {"method": ..., "config": <the resolved YAML>}``; read it with
    ``lovmm.models.checkpoints.checkpoint_identity`` (``lovmm fit --method NAME`` names the method).
    """

    def __init__(self, method: str | None, config: str) -> None:
        self.method, self.config = method, config

    def on_save_checkpoint(self, trainer: Any, pl_module: Any, checkpoint: dict[str, Any]) -> None:
        from lovmm.models.checkpoints import IDENTITY_KEY

        checkpoint[IDENTITY_KEY] = {"method": self.method, "config": self.config}
