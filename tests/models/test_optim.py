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


def _train_step(pairs, x):
    """One training step of each (network, optimiser) pair on the same input."""
    for net, opt in pairs:
        opt.zero_grad(set_to_none=True)
        net(x).square().mean().backward()
        opt.step()


@pytest.mark.parametrize("make", [lambda ps: adam(ps, 1e-2), lambda ps: torch.optim.Adam(ps, lr=1e-2, amsgrad=True),
                                  lambda ps: torch.optim.SGD(ps, lr=1e-2, momentum=0.9)])
def test_step_in_backward_equals_step_after_backward(make):
    a, b = _net(), _net()
    oa, ob = make(list(a.parameters())), make(list(b.parameters()))
    hooks = step_in_backward(ob)
    x = torch.randn(4, 3, 6, 6)
    for _ in range(3):
        _train_step(((a, oa), (b, ob)), x)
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


def test_adam_is_fused_on_cpu_unless_turned_off(monkeypatch):
    opt = adam([nn.Parameter(torch.zeros(3))], 1e-4)
    assert isinstance(opt, torch.optim.Adam) and opt.param_groups[0]["fused"] and opt.param_groups[0]["lr"] == 1e-4
    import lovmm.models.optim as optim

    monkeypatch.setattr(optim, "FUSED_ON_CPU", False)
    assert not optim.adam([nn.Parameter(torch.zeros(3))], 1e-4).param_groups[0]["fused"]


def test_fused_cpu_adam_in_backward_gives_the_single_tensor_adams_weights():
    a, b = _net(), _net()
    oa = torch.optim.Adam(list(a.parameters()), lr=1e-2)  # the single-tensor kernel
    ob = adam(list(b.parameters()), 1e-2)
    assert ob.param_groups[0]["fused"] and not oa.param_groups[0]["fused"]
    hooks = step_in_backward(ob)
    x = torch.randn(4, 3, 6, 6)
    for _ in range(5):
        _train_step(((a, oa), (b, ob)), x)
    for p, q in zip(a.parameters(), b.parameters()):
        assert torch.allclose(p, q, rtol=1e-6, atol=1e-7)
    for k, v in oa.state_dict()["state"].items():
        for name in ("exp_avg", "exp_avg_sq"):
            assert torch.allclose(v[name], ob.state_dict()["state"][k][name], rtol=1e-6, atol=1e-9)
    hooks.remove()


HEAP = """
import torch
from lovmm.models.modules import LOVMMModule
torch.set_num_threads(1)
torch.manual_seed(0)
shape = (320, 160)
stream = {"spatial": {"name": "transporter-resnet", "widths": [8, 16, 16, 32]},
          "semantic": {"name": "small-semantic", "widths": [8, 16, 32, 32]}, "text": {"name": "hashed-bow", "dim": 16}}
m = LOVMMModule(stream, n_rotations=8, crop_size=16, se3={"window": 3, "hidden": 16}, image_shape=shape, lr=1e-3)
m.log = lambda *a, **k: None
opt = m.configure_optimizers()
assert opt.param_groups[0]["fused"]
m.install_step_in_backward(opt)
g = torch.Generator().manual_seed(0)
img = torch.rand(2, 4, *shape, generator=g) * torch.tensor([1, 1, 1, 0.05]).view(1, 4, 1, 1)
batch = {"pick_img": img, "place_img": img, "lang": ["put the red block in the bowl"] * 2,
         "pick_px": torch.tensor([[10, 20], [300, 150]]), "place_px": torch.tensor([[160, 80], [5, 5]]),
         "place_yaw": torch.tensor([0.5, 3.0]), "place_roll": torch.zeros(2), "place_pitch": torch.zeros(2),
         "place_z": torch.zeros(2)}
for bf16 in (False, True, False, True):
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        loss = m.training_step(batch, 0)
    loss.backward()
    opt.step()
print("ok")
"""


def test_the_tiny_model_at_320x160_with_fused_cpu_adam_runs_clean_under_malloc_check():
    """The fit that once corrupted the heap (tiny widths at 320 x 160: the strided 8 -> 16 1 x 1
    shortcut), now with the fused CPU Adam stepping inside backward, float32 and bfloat16."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MALLOC_CHECK_": "3"}  # glibc aborts at the first corrupted chunk
    proc = subprocess.run([sys.executable, "-c", HEAP], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr[-800:]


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
