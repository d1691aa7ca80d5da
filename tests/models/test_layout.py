"""Memory layout of the streams' activations: channels_last end to end (oneDNN's bfloat16 kernels
run NHWC; on NCHW maps every convolution reordered its input and output, up to 5x slower), with the
same outputs and gradients as the contiguous layout."""

from __future__ import annotations

import pytest
import torch
from model_fixtures import TINY_SHAPE, TINY_STREAM
from torch.profiler import ProfilerActivity, profile

from lovmm.models.conv import Conv2d, bf16_weight
from lovmm.models.encoders import TransporterResNet
from lovmm.models.streams import Stream


def _is_nhwc(t: torch.Tensor) -> bool:
    return t.shape[1] == 1 or t.stride(1) == 1


@pytest.mark.parametrize("bf16", [False, True])
def test_every_convolution_of_a_stream_reads_channels_last_maps(bf16):
    torch.manual_seed(0)
    stream = Stream(TINY_STREAM, 16)
    seen: list[tuple[str, tuple[int, ...], tuple[int, ...]]] = []

    def hook(name):
        def pre(m, args):
            seen.append((name, tuple(args[0].shape), args[0].stride()))

        return pre

    for name, m in stream.named_modules():
        if isinstance(m, torch.nn.Conv2d):
            m.register_forward_pre_hook(hook(name))
    image = torch.rand(2, 4, *TINY_SHAPE)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        stream(image, torch.randn(2, 16)).float().sum().backward()
    assert len(seen) > 20
    nchw = [(n, s, st) for n, s, st in seen if not (s[1] == 1 or st[1] == 1)]
    assert not nchw, f"convolutions on NCHW maps: {nchw[:3]}"


@pytest.mark.parametrize("bf16", [False, True])
def test_channels_last_maps_give_the_contiguous_outputs_and_gradients(bf16):
    torch.manual_seed(0)
    enc = TransporterResNet(widths=(8, 8, 16, 16))
    x = torch.randn(2, 6, *TINY_SHAPE)
    results = []
    for fmt in (torch.contiguous_format, torch.channels_last):
        enc.zero_grad(set_to_none=True)
        xi = x.contiguous(memory_format=fmt).clone().requires_grad_()  # clone keeps the layout
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            out = enc(xi)[-1]
        (out.float() * torch.linspace(-1, 1, out.numel()).view_as(out)).sum().backward()
        results.append((out.float(), xi.grad, [p.grad.clone() for p in enc.parameters()]))
    (y0, gx0, gw0), (y1, gx1, gw1) = results
    tol = 3e-2 if bf16 else 1e-5
    assert torch.allclose(y1, y0, rtol=tol, atol=tol * y0.abs().max().item())
    assert torch.allclose(gx1, gx0, rtol=tol, atol=tol * gx0.abs().max().item())
    for a, b in zip(gw1, gw0):
        assert torch.allclose(a, b, rtol=tol, atol=tol * b.abs().max().item() + 1e-12)


def test_bf16_weight_is_cast_once_into_the_layout_onednn_runs():
    w = torch.randn(12, 8, 3, 3)
    x_nhwc = torch.randn(1, 8, 10, 6).contiguous(memory_format=torch.channels_last)
    wb = bf16_weight(w, x_nhwc)
    assert wb.dtype == torch.bfloat16 and wb.is_contiguous(memory_format=torch.channels_last)
    assert torch.equal(wb, w.to(torch.bfloat16))
    assert bf16_weight(w, torch.randn(1, 8, 10, 6)).is_contiguous()
    assert bf16_weight(w, x_nhwc[:, :, ::2, ::2]).is_contiguous(memory_format=torch.channels_last)

    # a training step of one layer copies its weight twice (the casts of forward and backward),
    # never once more for oneDNN's reorder
    conv = Conv2d(8, 12, 3, padding=1)
    x = x_nhwc.clone().requires_grad_()
    with profile(activities=[ProfilerActivity.CPU], record_shapes=True) as prof:
        with torch.autocast("cpu", dtype=torch.bfloat16):
            y = conv(x)
        y.float().sum().backward()
    copies = [e for e in prof.events() if e.name == "aten::copy_" and e.input_shapes and list(e.input_shapes[0]) == [12, 8, 3, 3]]
    assert len(copies) == 2


def test_bf16_inference_on_channels_last_maps_is_autocasts_convolution():
    torch.manual_seed(0)
    ref = torch.nn.Conv2d(8, 12, 3, padding=1)
    new = Conv2d(8, 12, 3, padding=1)
    new.load_state_dict(ref.state_dict())
    x = torch.randn(1, 8, 20, 10).contiguous(memory_format=torch.channels_last)
    with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
        assert torch.equal(ref(x), new(x))


@pytest.mark.parametrize("bf16", [False, True])
def test_gradients_stay_channels_last_through_strided_blocks(bf16):
    """The strided 1 x 1 shortcut subsamples its input (lovmm.models.conv.subsample): its gradient
    is channels_last like the block's other branch, so the sum and everything before it stay so."""
    torch.manual_seed(0)
    enc = TransporterResNet(widths=(8, 8, 16, 16))
    x = torch.randn(1, 6, *TINY_SHAPE).contiguous(memory_format=torch.channels_last).requires_grad_()
    grads = []

    def keep_grad(m, args, out):
        out.register_hook(grads.append)

    for stage in enc.down:
        stage.register_forward_hook(keep_grad)
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        out = enc(x)[-1]
    out.float().sum().backward()
    assert len(grads) == len(enc.down)
    assert all(_is_nhwc(g) for g in grads)
    assert _is_nhwc(x.grad)


def test_subsample_gradient_is_slicings_in_the_input_layout():
    from lovmm.models.conv import subsample

    for fmt in (torch.contiguous_format, torch.channels_last):
        x = torch.randn(2, 5, 9, 7).contiguous(memory_format=fmt).requires_grad_()
        y = subsample(x, (2, 3))
        assert torch.equal(y, x[:, :, ::2, ::3]) and y.is_contiguous(memory_format=fmt)
        g = torch.randn_like(y)
        (gx,) = torch.autograd.grad(y, x, g)
        (ref,) = torch.autograd.grad(x[:, :, ::2, ::3], x, g)
        assert torch.equal(gx, ref) and gx.is_contiguous(memory_format=fmt)
