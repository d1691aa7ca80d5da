"""correlate_fft's axis-at-a-time transforms give the 2-D FFT correlation's values and gradients."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from lovmm.models.heads import _fft_size, correlate_conv, correlate_fft


def correlate_fft_2d(query: torch.Tensor, key: torch.Tensor) -> torch.Tensor:
    """The former implementation: one rfft2 of the padded query and key, irfft2 of the channel sum."""
    c, c2 = query.shape[-2:]
    h, w = key.shape[-2:]
    lo = c // 2
    keypad = F.pad(key, (lo, c2 - 1 - lo, lo, c - 1 - lo))
    s = (_fft_size(keypad.shape[-2]), _fft_size(keypad.shape[-1]))
    work = torch.float64 if key.dtype == torch.float64 else torch.float32
    kf = torch.fft.rfft2(keypad.to(work), s=s)
    qf = torch.fft.rfft2(query.to(work), s=s)
    prod = (kf.unsqueeze(1) * qf.conj()).sum(dim=2)
    return torch.fft.irfft2(prod, s=s)[..., :h, :w].to(key.dtype)


@pytest.mark.parametrize("qshape, kshape", [
    ((2, 5, 3, 8, 8), (2, 3, 20, 13)),
    ((1, 4, 2, 7, 7), (1, 2, 9, 11)),
    ((2, 3, 1, 6, 5), (2, 1, 16, 8)),
    ((1, 36, 3, 16, 16), (1, 3, 64, 32)),
])
def test_axis_at_a_time_fft_equals_the_2d_fft(qshape, kshape):
    torch.manual_seed(0)
    q = torch.randn(*qshape, dtype=torch.float64, requires_grad=True)
    k = torch.randn(*kshape, dtype=torch.float64, requires_grad=True)
    a, b = correlate_fft(q, k), correlate_fft_2d(q, k)
    assert a.shape == b.shape == (kshape[0], qshape[1], *kshape[-2:])
    assert torch.allclose(a, b, atol=1e-10)
    g = torch.randn_like(a)
    ga, gb = torch.autograd.grad((a * g).sum(), (q, k)), torch.autograd.grad((b * g).sum(), (q, k))
    for x, y in zip(ga, gb):
        assert torch.allclose(x, y, atol=1e-10)
    assert torch.allclose(a, correlate_conv(q.detach(), k.detach()), atol=1e-10)


@pytest.mark.parametrize("dtype", [torch.float32, torch.bfloat16])
def test_float32_and_bfloat16_inputs(dtype):
    torch.manual_seed(0)
    q = torch.randn(1, 6, 3, 16, 16).to(dtype)
    k = torch.randn(1, 3, 40, 24).to(dtype)
    a, b = correlate_fft(q, k), correlate_fft_2d(q, k)
    assert a.dtype == b.dtype == dtype
    ref = correlate_fft(q.double(), k.double())
    tol = 1e-4 if dtype == torch.float32 else 2e-2  # bfloat16: the output's rounding
    scale = ref.abs().max().item()
    assert torch.allclose(a.double(), ref, atol=tol * scale)
    assert torch.allclose(a.double(), b.double(), atol=tol * scale)
