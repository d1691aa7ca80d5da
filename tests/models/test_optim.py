"""lovmm.models.optim: Adam stepped inside the backward pass gives the weights a step after it gives."""

from __future__ import annotations

import types

import pytest
import torch
from torch import nn

from lovmm.models.optim import adam, step_in_backward, step_in_backward_allowed


def _net() -> nn.Module:
    torch.manual_seed(0)
    return nn.Sequential(nn.Conv2d(3, 8, 3, padding=1), nn.ReLU(), nn.Conv2d(8, 2, 1), nn.Flatten(), nn.Linear(2 * 36, 3))


@pytest.mark.parametrize("make", [lambda ps: adam(ps, 1e-2), lambda ps: torch.optim.Adam(ps, lr=1e-2, amsgrad=True),
                                  lambda ps: torch.optim.SGD(ps, lr=1e-2, momentum=0.9)])
def test_step_in_backward_equals_step_after_backward(make):
    a, b = _net(), _net()
    oa, ob = make(list(a.parameters())), make(list(b.parameters()))
    hooks = step_in_backward(ob)
    x = torch.randn(4, 3, 6, 6)
    for _ in range(3):
        for net, opt in ((a, oa), (b, ob)):
            opt.zero_grad(set_to_none=True)
            net(x).square().mean().backward()
            opt.step()
        assert all(p.grad is None for p in b.parameters())  # never all held at once
    assert all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters()))
    # the optimiser's own state holds what it would hold (checkpoints resume the same way)
    sa, sb = oa.state_dict()["state"], ob.state_dict()["state"]
    assert sa.keys() == sb.keys()
    for k in sa:
        for name, v in sa[k].items():
            assert torch.equal(torch.as_tensor(v), torch.as_tensor(sb[k][name])), name
    hooks.remove()
    ob.zero_grad()
    b(x).sum().backward()
    assert all(p.grad is not None for p in b.parameters())  # hooks removed: plain gradients again


def test_adam_is_not_fused_on_cpu_unless_asked(monkeypatch):
    # the fused CPU kernel corrupted the heap in a real 320 x 160 fit (see lovmm.models.optim.adam)
    opt = adam([nn.Parameter(torch.zeros(3))], 1e-4)
    assert isinstance(opt, torch.optim.Adam) and not opt.param_groups[0]["fused"] and opt.param_groups[0]["lr"] == 1e-4
    import lovmm.models.optim as optim

    monkeypatch.setattr(optim, "FUSED_ON_CPU", True)
    assert optim.adam([nn.Parameter(torch.zeros(3))], 1e-4).param_groups[0]["fused"]


def test_step_in_backward_is_ruled_out_where_all_gradients_are_needed():
    def trainer(**kw):
        base = {"world_size": 1, "accumulate_grad_batches": 1, "gradient_clip_val": None,
                "precision_plugin": types.SimpleNamespace(precision="bf16-mixed")}
        return types.SimpleNamespace(**{**base, **kw})

    assert step_in_backward_allowed(trainer()) is None
    assert "2 processes" in step_in_backward_allowed(trainer(world_size=2))
    assert "accumulated" in step_in_backward_allowed(trainer(accumulate_grad_batches=4))
    assert "clipped" in step_in_backward_allowed(trainer(gradient_clip_val=1.0))
    assert "scales the loss" in step_in_backward_allowed(trainer(precision_plugin=types.SimpleNamespace(precision="16-mixed")))
