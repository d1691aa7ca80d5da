"""The optimiser of the manipulation modules: Adam, fused on CPU, stepped inside the backward pass.

Adam is elementwise per parameter (no global gradient norm), so updating each parameter as soon
as its gradient is complete and dropping that gradient at once gives the same weights as one
step after the whole backward pass, without ever holding every gradient: at the paper's widths
(about 350 M trained parameters) that is 1.4 GB of float32 less at the peak.
:func:`step_in_backward` does it with ``Tensor.register_post_accumulate_grad_hook`` on the
optimiser's own parameters, state and code path (so checkpoints and resuming are unchanged);
the optimiser's regular ``step()`` afterwards finds no gradients and does nothing.

It cannot apply where something must see all gradients before the update: gradient clipping,
gradient accumulation over several batches, loss scaling (``16-mixed``), or data-parallel
training (DDP reduces gradients after they are accumulated). :func:`step_in_backward_allowed`
says which of these rules it out for a Lightning trainer.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import torch

log = logging.getLogger(__name__)


FUSED_ON_CPU = True  # see adam()


def adam(params: list[torch.nn.Parameter], lr: float) -> torch.optim.Adam:
    """Adam at ``lr``; the fused single-pass kernel when all parameters are on CPU or CUDA.

    On CPU the fused kernel is 5x faster than the single-tensor one (one thread: 0.37 against
    1.84 s per step for the paper model's 285 M trained parameters) and gives the same weights
    (tests/models/test_optim.py). It was off on CPU for a while: it was part of a real ``lovmm
    fit`` (tiny config, 320 x 160) that corrupted the heap (glibc: ``free(): invalid next size``).
    That corruption was oneDNN's weight gradient of the tiny config's strided 1 x 1 shortcut
    (8 -> 16 channels at 320 x 160) on channels_last maps (``lovmm.models.conv``, which now runs
    it as an unstrided convolution); the same model at 320 x 160 with the fused kernel runs clean
    under ``MALLOC_CHECK_=3`` (tests/models/test_optim.py). ``FUSED_ON_CPU = False`` turns it off."""
    devices = {p.device.type for p in params}
    allowed = {"cpu", "cuda"} if FUSED_ON_CPU else {"cuda"}
    fused = bool(params) and devices <= allowed and all(p.is_floating_point() for p in params)
    return torch.optim.Adam(params, lr=lr, fused=fused or None)


class StepInBackward:
    """Hooks that run ``optimizer``'s update of each parameter once its gradient is complete.

    For ``torch.optim.Adam`` the update is the functional ``torch.optim.adam.adam`` on the
    optimiser's own state and hyper-parameters (its states are created at once, zero as Adam
    creates them at its first step, so that they sit in memory before the activations of the
    first step rather than between them); any other optimiser runs its own ``step()`` with its
    parameter list narrowed to the one parameter. ``remove()`` takes the hooks off again.
    """

    def __init__(self, optimizer: torch.optim.Optimizer) -> None:
        self.optimizer = optimizer
        self.handles = []
        functional = type(optimizer) is torch.optim.Adam
        for group in optimizer.param_groups:
            for p in group["params"]:
                if not p.requires_grad:
                    continue
                if functional:
                    self._init_adam_state(group, p)
                hook = self._adam_hook(group) if functional else self._step_hook(group)
                self.handles.append(p.register_post_accumulate_grad_hook(hook))

    def _init_adam_state(self, group: dict[str, Any], p: torch.Tensor) -> None:
        state = self.optimizer.state[p]
        if state:
            return
        on_device = group["capturable"] or group["fused"]
        state["step"] = torch.zeros((), dtype=torch.float32, device=p.device if on_device else "cpu")
        state["exp_avg"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        state["exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)
        if group["amsgrad"]:
            state["max_exp_avg_sq"] = torch.zeros_like(p, memory_format=torch.preserve_format)

    def _adam_hook(self, group: dict[str, Any]) -> Callable[[torch.Tensor], None]:
        from torch.optim.adam import adam as adam_update

        opt = self.optimizer

        def hook(p: torch.Tensor) -> None:
            state = opt.state[p]
            if not state:  # a state dict loaded without it (or cleared)
                self._init_adam_state(group, p)
            beta1, beta2 = group["betas"]
            with torch.no_grad():
                adam_update(
                    [p], [p.grad], [state["exp_avg"]], [state["exp_avg_sq"]],
                    [state["max_exp_avg_sq"]] if group["amsgrad"] else [], [state["step"]],
                    foreach=False, capturable=group["capturable"], differentiable=False, fused=group["fused"],
                    decoupled_weight_decay=group.get("decoupled_weight_decay", False),
                    amsgrad=group["amsgrad"], beta1=beta1, beta2=beta2, lr=group["lr"],
                    weight_decay=group["weight_decay"], eps=group["eps"], maximize=group["maximize"],
                )
            p.grad = None

        return hook

    def _step_hook(self, group: dict[str, Any]) -> Callable[[torch.Tensor], None]:
        opt = self.optimizer

        def hook(p: torch.Tensor) -> None:
            # the optimiser's own step() on this one parameter: same state, same kernel
            saved = [g["params"] for g in opt.param_groups]
            try:
                for g in opt.param_groups:
                    g["params"] = [p] if g is group else []
                opt.step()
            finally:
                for g, ps in zip(opt.param_groups, saved):
                    g["params"] = ps
            p.grad = None

        return hook

    def remove(self) -> None:
        for h in self.handles:
            h.remove()
        self.handles = []


def step_in_backward(optimizer: torch.optim.Optimizer) -> StepInBackward:
    """Install per-parameter update hooks on ``optimizer``'s parameters (see the module docs)."""
    return StepInBackward(optimizer)


def step_in_backward_allowed(trainer: Any) -> str | None:
    """None when a Lightning ``trainer``'s settings allow stepping in the backward pass, else why not."""
    if getattr(trainer, "world_size", 1) != 1:
        return f"training runs on {trainer.world_size} processes (gradients are reduced after the backward pass)"
    if getattr(trainer, "accumulate_grad_batches", 1) != 1:
        return f"gradients are accumulated over {trainer.accumulate_grad_batches} batches"
    if getattr(trainer, "gradient_clip_val", None):
        return "gradients are clipped"
    precision = str(getattr(getattr(trainer, "precision_plugin", None), "precision", getattr(trainer, "precision", "")))
    if precision.startswith("16"):
        return f"precision {precision} scales the loss"
    return None


__all__ = ["StepInBackward", "adam", "step_in_backward", "step_in_backward_allowed"]
