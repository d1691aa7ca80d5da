"""lovmm.models.conv.Conv2d: nn.Conv2d in float32; under CPU bfloat16 autocast the same outputs and
gradients as autocast's own convolution, without a bfloat16 copy of the weight kept for backward."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from lovmm.models import conv as conv_mod
from lovmm.models.conv import Conv2d

CASES = [
    # (in, out, kernel, stride, padding, bias, H, W): 1x1; 3x3 on a small map (im2col weight
    # gradient); 3x3 strided; 3x3 on a map above IM2COL_MAX_PIXELS (oneDNN's weight gradient)
    (16, 8, 1, 1, 0, True, 12, 10),
    (16, 8, 1, 2, 0, False, 12, 10),
    (8, 12, 3, 1, 1, True, 10, 6),
    (8, 12, 3, 2, 1, False, 10, 6),
    (4, 6, 3, 1, 1, True, 40, 20),
]


def _pair(cin, cout, k, stride, pad, bias):
    torch.manual_seed(0)
    ref = nn.Conv2d(cin, cout, k, stride=stride, padding=pad, bias=bias)
    new = Conv2d(cin, cout, k, stride=stride, padding=pad, bias=bias)
    new.load_state_dict(ref.state_dict())
    return ref, new


def _run(m, x, autocast: bool):
    m.zero_grad(set_to_none=True)
    x = x.detach().clone().requires_grad_()
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=autocast):
        y = m(x)
    (y.float() * torch.linspace(-1, 1, y.numel()).view_as(y)).sum().backward()
    return y, x.grad, m.weight.grad, None if m.bias is None else m.bias.grad


@pytest.mark.parametrize("cin, cout, k, stride, pad, bias, h, w", CASES)
@pytest.mark.parametrize("channels_last", [False, True])
def test_bf16_path_matches_autocast(cin, cout, k, stride, pad, bias, h, w, channels_last):
    ref, new = _pair(cin, cout, k, stride, pad, bias)
    x = torch.randn(2, cin, h, w)
    if channels_last:
        x = x.contiguous(memory_format=torch.channels_last)
        ref, new = ref.to(memory_format=torch.channels_last), new.to(memory_format=torch.channels_last)
    y0, gx0, gw0, gb0 = _run(ref, x, True)
    y1, gx1, gw1, gb1 = _run(new, x, True)
    assert y1.dtype == y0.dtype == torch.bfloat16 and torch.equal(y1, y0)
    assert gx1.dtype == gx0.dtype and torch.allclose(gx1, gx0, rtol=1e-2, atol=1e-2)
    assert gw1.dtype == gw0.dtype == torch.float32
    # both accumulate in float32; bfloat16 rounding of the result differs at most by an ulp or so
    assert torch.allclose(gw1, gw0, rtol=2e-2, atol=2e-2 * gw0.abs().max().item())
    if bias:
        assert torch.allclose(gb1, gb0, rtol=2e-2, atol=1e-2)


def test_float32_and_no_grad_are_plain_conv2d():
    ref, new = _pair(8, 12, 3, 1, 1, True)
    x = torch.randn(1, 8, 9, 7)
    for a, b in zip(_run(ref, x, False), _run(new, x, False)):
        assert torch.equal(a, b)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        assert torch.equal(ref(x), new(x))


def test_no_bfloat16_weight_copy_is_kept_for_backward():
    """autocast keeps a bf16 copy of the weight alive until backward; this layer keeps the fp32 one."""
    _, new = _pair(32, 32, 3, 1, 1, False)
    ref, _ = _pair(32, 32, 3, 1, 1, False)
    x = torch.randn(1, 32, 8, 8)

    def saved_bf16_weights(m) -> int:
        seen = []

        def pack(t):
            seen.append((tuple(t.shape), t.dtype))
            return t

        with torch.autograd.graph.saved_tensors_hooks(pack, lambda t: t), torch.autocast("cpu", dtype=torch.bfloat16):
            m(x.requires_grad_())
        return sum(1 for shape, dt in seen if shape == tuple(m.weight.shape) and dt == torch.bfloat16)

    assert saved_bf16_weights(ref) == 1
    assert saved_bf16_weights(new) == 0


def test_weight_grad_methods_agree():
    """The im2col / 1x1 matmul weight gradients equal oneDNN's own (float32, exact products)."""
    torch.manual_seed(1)
    cases = [(k, pad, stride, hw) for k, pad, stride in ((3, 1, 1), (3, 1, 2), (1, 0, 1), (1, 0, 2)) for hw in ((9, 8), (30, 20))]
    for k, pad, stride, hw in cases:  # 9 x 8: im2col; 30 x 20 (> IM2COL_MAX_PIXELS at stride 1): oneDNN
        x = torch.randn(2, 6, *hw)
        w = torch.randn(5, 6, k, k)
        g = torch.randn_like(torch.nn.functional.conv2d(x, w, stride=stride, padding=pad))
        ref = torch.ops.aten.convolution_backward(g, x, w, None, [stride] * 2, [pad] * 2, [1, 1], False, [0, 0], 1,
                                                  [False, True, False])[1]
        for fmt in (torch.contiguous_format, torch.channels_last):
            like = w.contiguous(memory_format=fmt)
            got = conv_mod.weight_grad(x, g, like, (stride, stride), (pad, pad), (1, 1), 1)
            assert torch.allclose(got, ref, rtol=1e-4, atol=1e-4), (k, stride, hw, fmt)
            assert got.stride() == like.stride() or k == 1  # the parameter's layout: autograd keeps it as is


def test_strided_pointwise_conv_is_the_unstrided_one_on_the_subsampled_input():
    torch.manual_seed(0)
    ref, new = _pair(6, 10, 1, 2, 0, True)
    x = torch.randn(2, 6, 11, 8)  # contiguous: nn.Conv2d's own kernel is safe here
    for autocast in (False, True):
        got, want = _run(new, x, autocast), _run(ref, x, autocast)
        for a, b in zip(got, want):
            assert a.shape == b.shape and torch.allclose(a.float(), b.float(), rtol=2e-2, atol=2e-2)


CRASH = """
import torch
from lovmm.models.conv import Conv2d
torch.set_num_threads(1)
for _ in range(5):
    m = Conv2d(8, 16, 1, stride=2).to(memory_format=torch.channels_last)
    x = torch.randn(1, 8, 320, 160).contiguous(memory_format=torch.channels_last).requires_grad_()
    m(x).square().sum().backward()
print("ok")
"""


def test_the_heap_corrupting_strided_pointwise_case_runs_clean():
    """torch 2.14.1's oneDNN weight gradient of this 1 x 1 stride-2 convolution on channels_last maps
    writes past its buffer (with nn.Conv2d this script dies: free(): invalid next size / SIGSEGV)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "MALLOC_CHECK_": "3"}  # glibc aborts at the first corrupted chunk
    proc = subprocess.run([sys.executable, "-c", CRASH], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr[-500:]


MATMUL_CASES = [
    # (in, out, kernel, stride, padding, dilation, bias, H, W): maps small and outputs wide enough
    # that use_matmul picks the im2col + matrix product path
    (32, 64, 3, 1, 1, 1, True, 4, 3),
    (48, 96, 3, 2, 1, 1, False, 7, 5),
    (16, 80, 3, 1, 2, 2, True, 5, 4),
    (8, 64, (3, 1), 1, (1, 0), 1, True, 4, 4),
]


@pytest.mark.parametrize("cin, cout, k, stride, pad, dil, bias, h, w", MATMUL_CASES)
@pytest.mark.parametrize("batch", [1, 2])
def test_matmul_path_matches_autocast(cin, cout, k, stride, pad, dil, bias, h, w, batch):
    torch.manual_seed(0)
    ref = nn.Conv2d(cin, cout, k, stride=stride, padding=pad, dilation=dil, bias=bias)
    new = Conv2d(cin, cout, k, stride=stride, padding=pad, dilation=dil, bias=bias)
    new.load_state_dict(ref.state_dict())
    x = torch.randn(batch, cin, h, w).contiguous(memory_format=torch.channels_last)
    assert conv_mod.use_matmul(x, new.weight, new.stride, new.padding, new.dilation, 1)
    y0, gx0, gw0, gb0 = _run(ref, x, True)
    y1, gx1, gw1, gb1 = _run(new, x, True)
    assert y1.dtype == y0.dtype == torch.bfloat16 and y1.shape == y0.shape
    assert y1.is_contiguous(memory_format=torch.channels_last)
    scale = y0.float().abs().max().item()
    assert torch.allclose(y1.float(), y0.float(), rtol=2e-2, atol=1e-2 * scale)
    assert gx1.dtype == gx0.dtype and gx1.is_contiguous(memory_format=torch.channels_last)
    assert torch.allclose(gx1, gx0, rtol=2e-2, atol=2e-2 * gx0.abs().max().item())
    assert gw1.dtype == torch.float32 and gw1.shape == gw0.shape and gw1.is_contiguous()
    assert torch.allclose(gw1, gw0, rtol=2e-2, atol=2e-2 * gw0.abs().max().item())
    if bias:
        assert torch.allclose(gb1, gb0, rtol=2e-2, atol=2e-2 * gb0.abs().max().item())
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        a, b = ref(x).float(), new(x).float()
    assert torch.allclose(b, a, rtol=2e-2, atol=1e-2 * a.abs().max().item())


def test_matmul_path_is_taken_for_the_paper_models_wide_small_maps_only():
    def use(cin, cout, h, w, k=3, n=1):
        x = torch.empty(n, cin, h, w)
        return conv_mod.use_matmul(x, torch.empty(cout, cin, k, k), (1, 1), (k // 2,) * 2, (1, 1), 1)

    assert use(2048, 1024, 10, 5) and use(2048, 1024, 20, 10) and use(1024, 1024, 20, 10) and use(1024, 512, 10, 5)
    assert use(2048, 1024, 10, 5, n=8)
    assert not use(1280, 128, 20, 10)  # thin output: oneDNN is faster
    assert not use(512, 512, 40, 20)  # above IM2COL_MAX_PIXELS
    assert not use(64, 64, 320, 160) and not use(1024, 256, 20, 10, k=1)


def test_matmul_path_output_takes_an_inplace_relu():
    torch.manual_seed(0)
    m = nn.Sequential(Conv2d(32, 64, 3, padding=1), nn.ReLU(inplace=True))
    ref = nn.Sequential(nn.Conv2d(32, 64, 3, padding=1), nn.ReLU(inplace=True))
    ref.load_state_dict(m.state_dict())
    x = torch.randn(1, 32, 4, 3).contiguous(memory_format=torch.channels_last)
    assert conv_mod.use_matmul(x, m[0].weight, (1, 1), (1, 1), (1, 1), 1)
    grads = []
    for net in (ref, m):
        xi = x.clone().requires_grad_()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            y = net(xi)
        y.float().square().sum().backward()
        grads.append((y.float(), xi.grad, net[0].weight.grad))
    for a, b in zip(*grads):
        assert torch.allclose(b, a, rtol=2e-2, atol=2e-2 * a.abs().max().item())
