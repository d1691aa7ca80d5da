"""``Conv2d``: ``nn.Conv2d`` whose bfloat16-autocast path on CPU computes weight gradients fast.

Under ``torch.autocast("cpu", dtype=torch.bfloat16)`` (``precision: bf16-mixed``) PyTorch runs a
convolution's forward and input gradient in oneDNN, which is fast on CPUs with AMX, but
oneDNN's bfloat16 *weight* gradient is slow where the feature map is small and the channels
many: 12-75 GFLOP/s for the paper model's 20 x 10 maps at 1024 channels and its 1 x 1
convolutions, against 200-250 GFLOP/s for the same product as one bfloat16 matrix multiply
(2 threads, Intel Xeon with AMX; ``benchmarks/results/``). So, under bfloat16 autocast on CPU,
this layer is an autograd function that

* computes the output and the input gradient with the same oneDNN kernels autocast uses,
* computes the weight gradient as a matrix product: ``grad_out^T @ input`` for 1 x 1
  convolutions, ``grad_out @ im2col(input)^T`` for k x k ones with fewer than
  ``IM2COL_MAX_PIXELS`` output pixels in the batch, oneDNN's own kernel on larger maps (where
  it is fast),
* keeps the float32 weight for the backward pass and casts it again there instead of holding a
  bfloat16 copy of every weight from the forward to the backward pass (0.7 GB at the paper's
  widths),
* casts the weight straight into the layout oneDNN runs the convolution in (channels_last for
  channels_last maps, :func:`bf16_weight`): one copy where a cast and oneDNN's reorder made two.

Inference (no grad) under bfloat16 autocast is autocast's own convolution with the weight cast
the same way.

The function and its gradients are the same (the products accumulate in float32 as oneDNN's
do; tests/models/test_conv.py checks them against autocast's). In float32, on other devices,
or without autocast, it is ``nn.Conv2d`` unchanged.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

BF16 = torch.bfloat16
# below this many output pixels (20 x 10 maps at 320 x 160 input) a k x k weight gradient is faster
# as im2col + matmul than in oneDNN (measured: 111-150 against 30-69 GFLOP/s per thread)
IM2COL_MAX_PIXELS = 512
# ... and there a k x k convolution with at least this many output channels per output pixel runs
# forward and backward as matrix products too (see use_matmul)
MATMUL_MIN_COUT_PER_PIXEL = 2


def _autocast_bf16_cpu(x: torch.Tensor) -> bool:
    return (
        x.device.type == "cpu"
        and torch.is_autocast_enabled("cpu")
        and torch.get_autocast_dtype("cpu") == BF16
    )


def _nhwc_rows(t: torch.Tensor) -> torch.Tensor:
    """(N, C, H, W) -> (N*H*W, C) (a view for channels_last tensors)."""
    return t.permute(0, 2, 3, 1).reshape(-1, t.shape[1])


def weight_grad(x: torch.Tensor, g: torch.Tensor, weight: torch.Tensor, stride, padding, dilation, groups: int) -> torch.Tensor:
    """Gradient (float32, in ``weight``'s memory format) of a convolution's weight given its input
    ``x`` and output gradient ``g``. In the weight's own layout, autograd stores it as it is
    (another layout would be copied into the parameter's, a full pass over the weight)."""
    cout, cin_g, kh, kw = weight.shape
    channels_last = weight.dim() == 4 and weight.is_contiguous(memory_format=torch.channels_last) and not weight.is_contiguous()
    if groups == 1 and (kh, kw) == (1, 1) and tuple(padding) == (0, 0):
        xs = x[:, :, :: stride[0], :: stride[1]] if tuple(stride) != (1, 1) else x
        gw = _nhwc_rows(g).t() @ _nhwc_rows(xs)  # (cout, cin)
        return gw.float().view(cout, cin_g, 1, 1)
    n = x.shape[0]
    if groups == 1 and n * g.shape[-2] * g.shape[-1] < IM2COL_MAX_PIXELS:
        cols = F.unfold(x, (kh, kw), dilation=dilation, padding=padding, stride=stride)  # (N, cin*kh*kw, L)
        if channels_last:  # rows in (kh, kw, cin) order: the product comes out as an OHWI weight
            cols = cols.view(n, cin_g, kh * kw, -1).transpose(1, 2).reshape(n, kh * kw * cin_g, -1)
        # one product over all N * L output pixels: (cout, N*L) @ (N*L, cin*kh*kw)
        gm = g.permute(1, 0, 2, 3).reshape(cout, -1)
        cols = cols.permute(1, 0, 2).reshape(cols.shape[1], -1)
        gw = (gm @ cols.t()).float()
        if channels_last:
            return gw.view(cout, kh, kw, cin_g).permute(0, 3, 1, 2)
        return gw.view(cout, cin_g, kh, kw)
    fmt = torch.channels_last if channels_last else torch.contiguous_format
    w = torch.empty(tuple(weight.shape), dtype=x.dtype, device=x.device, memory_format=fmt)
    gw = torch.ops.aten.convolution_backward(
        g, x, w, None, list(stride), list(padding), list(dilation), False, [0, 0], groups, [False, True, False]
    )[1]
    return gw.float()


def bf16_weight(weight: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """``weight`` in bfloat16, in the memory format oneDNN will run ``x``'s convolution in.

    oneDNN runs a convolution in NHWC when its input is channels_last and then reorders a
    contiguous weight to channels_last on every call (a second full copy after the cast): one
    cast straight into that layout does both at once. The copy is a temporary; the parameter
    itself stays contiguous (``_ManipulationModule._finish_setup``)."""
    # channels first stride 1 (channels_last, or a strided view of it), as torch's suggest_memory_format
    if weight.dim() == 4 and x.dim() == 4 and x.shape[1] > 1 and x.stride(1) == 1 and not x.is_contiguous():
        return weight.to(BF16, memory_format=torch.channels_last)
    return weight.to(BF16)


def _out_size(n: int, k: int, stride: int, padding: int, dilation: int) -> int:
    return (n + 2 * padding - dilation * (k - 1) - 1) // stride + 1


def use_matmul(x: torch.Tensor, weight: torch.Tensor, stride, padding, dilation, groups: int) -> bool:
    """Whether a bfloat16 k x k convolution runs as im2col + matrix products (:func:`matmul_conv`).

    Where the map is small and the weight big (the paper model's 1024- and 2048-channel 3 x 3
    convolutions at 20 x 10 and 10 x 5), oneDNN's convolution is bound by the weight: it casts
    it into channels_last and reorders it again into its own blocked layout on every call, for a
    product over a few hundred pixels. As matrix products the weight is read as it is (a plain
    cast): measured on one thread, forward + input gradient of 2048 -> 1024 at 10 x 5 in 88 ms
    instead of 203 ms, 1024 -> 1024 at 20 x 10 in 39 ms instead of 72 ms; oneDNN stays faster
    for thin outputs (1280 -> 128 at 20 x 10) and larger maps, hence the rule: fewer than
    ``IM2COL_MAX_PIXELS`` output pixels in the batch and at least ``MATMUL_MIN_COUT_PER_PIXEL``
    output channels per output pixel."""
    if groups != 1 or weight.dim() != 4 or x.dim() != 4 or not weight.is_contiguous():
        return False
    cout, _, kh, kw = weight.shape
    if (kh, kw) == (1, 1):
        return False
    ho = _out_size(x.shape[-2], kh, stride[0], padding[0], dilation[0])
    wo = _out_size(x.shape[-1], kw, stride[1], padding[1], dilation[1])
    pixels = x.shape[0] * ho * wo
    return 0 < pixels < IM2COL_MAX_PIXELS and cout >= MATMUL_MIN_COUT_PER_PIXEL * pixels


def matmul_conv(xb: torch.Tensor, wb: torch.Tensor, bb: torch.Tensor | None, stride, padding, dilation):
    """The convolution of bfloat16 ``xb`` with contiguous bfloat16 ``wb`` as one matrix product
    ``im2col(x)^T @ W^T`` (float32 accumulation, bfloat16 result, as oneDNN's), channels_last out;
    also returns the im2col columns (N, cin*kh*kw, L) for the backward pass."""
    n = xb.shape[0]
    cout, _, kh, kw = wb.shape
    ho = _out_size(xb.shape[-2], kh, stride[0], padding[0], dilation[0])
    wo = _out_size(xb.shape[-1], kw, stride[1], padding[1], dilation[1])
    cols = F.unfold(xb, (kh, kw), dilation=dilation, padding=padding, stride=stride)  # (N, K, L)
    rows = cols.transpose(1, 2).reshape(n * ho * wo, -1)  # (N*L, K), a view for N = 1
    wm = wb.view(cout, -1)
    # the product is written straight into a channels_last output (a tensor of its own, not a view:
    # in-place ReLUs may follow)
    out = torch.empty((n, cout, ho, wo), dtype=xb.dtype, device=xb.device, memory_format=torch.channels_last)
    y = out.permute(0, 2, 3, 1).view(n * ho * wo, cout)
    if bb is None:
        torch.mm(rows, wm.t(), out=y)
    else:
        torch.addmm(bb, rows, wm.t(), out=y)
    return out, cols


class _BF16MatmulConv(torch.autograd.Function):
    """:func:`matmul_conv` with its gradients as matrix products (see :func:`use_matmul`)."""

    @staticmethod
    def forward(ctx, x, weight, bias, stride, padding, dilation):
        xb = x.to(BF16)
        bb = None if bias is None else bias.to(BF16)
        with torch.autocast("cpu", enabled=False):
            out, cols = matmul_conv(xb, weight.to(BF16), bb, stride, padding, dilation)
        ctx.save_for_backward(cols, weight)
        ctx.conf = (tuple(x.shape), stride, padding, dilation, x.dtype, bias is not None)
        return out

    @staticmethod
    def backward(ctx, g):
        cols, weight = ctx.saved_tensors
        shape, stride, padding, dilation, x_dtype, has_bias = ctx.conf
        cout, cin, kh, kw = weight.shape
        g = g.to(BF16)
        gx = gw = gb = None
        with torch.autocast("cpu", enabled=False):
            grows = _nhwc_rows(g)  # (N*L, cout), a view for channels_last g
            if ctx.needs_input_grad[0]:
                gcols = grows @ weight.to(BF16).view(cout, -1)  # (N*L, K)
                gcols = gcols.view(shape[0], -1, gcols.shape[1]).transpose(1, 2).float()  # (N, K, L)
                # col2im sums the overlapping columns in float32 (oneDNN accumulates in float32 too)
                gx = F.fold(gcols, shape[-2:], (kh, kw), dilation=dilation, padding=padding, stride=stride)
                gx = gx.to(x_dtype, memory_format=torch.channels_last)
            if ctx.needs_input_grad[1]:
                rows = cols.transpose(1, 2).reshape(grows.shape[0], -1)  # (N*L, K)
                gw = (grows.t() @ rows).float().view(cout, cin, kh, kw)
            if has_bias and ctx.needs_input_grad[2]:
                gb = grows.sum(dim=0).float()
        return gx, gw, gb, None, None, None


class _BF16Conv(torch.autograd.Function):
    @staticmethod
    def forward(ctx, x, weight, bias, stride, padding, dilation, groups):
        xb = x.to(BF16)
        wb = bf16_weight(weight, xb)
        bb = None if bias is None else bias.to(BF16)
        with torch.autocast("cpu", enabled=False):
            out = F.conv2d(xb, wb, bb, stride, padding, dilation, groups)
        ctx.save_for_backward(xb, weight)
        ctx.conf = (stride, padding, dilation, groups, x.dtype, bias is not None)
        return out

    @staticmethod
    def backward(ctx, g):
        xb, weight = ctx.saved_tensors
        stride, padding, dilation, groups, x_dtype, has_bias = ctx.conf
        g = g.to(BF16)
        gx = gw = gb = None
        with torch.autocast("cpu", enabled=False):
            if ctx.needs_input_grad[0]:
                wb = bf16_weight(weight, xb)
                gx = torch.ops.aten.convolution_backward(
                    g, xb, wb, None, list(stride), list(padding), list(dilation), False, [0, 0], groups,
                    [True, False, False],
                )[0].to(x_dtype)
            if ctx.needs_input_grad[1]:
                gw = weight_grad(xb, g, weight, stride, padding, dilation, groups)
            if has_bias and ctx.needs_input_grad[2]:
                # summed in bfloat16 storage (float32 accumulation) as oneDNN's bias gradient, without a
                # float32 copy of the whole output gradient
                gb = g.sum(dim=(0, 2, 3)).float()
        return gx, gw, gb, None, None, None, None


def _like(x: torch.Tensor) -> torch.memory_format:
    return torch.channels_last if x.dim() == 4 and x.shape[1] > 1 and x.stride(1) == 1 else torch.contiguous_format


class _Subsample(torch.autograd.Function):
    """``x[:, :, ::sh, ::sw]`` as a dense tensor in ``x``'s memory format, whose gradient is in that
    format too (autograd's own slicing gradient is a contiguous, i.e. NCHW, tensor: added to the
    channels_last gradient of the block's other branch it turned the gradients before it NCHW)."""

    @staticmethod
    def forward(ctx, x, sh, sw):
        ctx.shape, ctx.step, ctx.fmt = tuple(x.shape), (sh, sw), _like(x)
        return x[:, :, ::sh, ::sw].contiguous(memory_format=ctx.fmt)

    @staticmethod
    def backward(ctx, g):
        sh, sw = ctx.step
        gx = torch.empty(ctx.shape, dtype=g.dtype, device=g.device, memory_format=ctx.fmt).zero_()
        gx[:, :, ::sh, ::sw] = g
        return gx, None, None


def subsample(x: torch.Tensor, stride) -> torch.Tensor:
    """Every ``stride``-th row and column of (N, C, H, W) ``x`` (see :class:`_Subsample`)."""
    return _Subsample.apply(x, int(stride[0]), int(stride[1]))


def _pointwise_strided(conv: nn.Conv2d) -> bool:
    return (
        tuple(conv.kernel_size) == (1, 1) and tuple(conv.stride) != (1, 1)
        and not isinstance(conv.padding, str) and tuple(conv.padding) == (0, 0) and conv.padding_mode == "zeros"
    )


class Conv2d(nn.Conv2d):
    """``nn.Conv2d`` (same parameters and state dict) with the fast bfloat16 path described above.

    A strided 1 x 1 convolution runs as the unstrided one on the subsampled input (the same
    function and gradients): oneDNN's own weight gradient of a strided 1 x 1 convolution on
    channels_last maps corrupts the heap for some shapes in torch 2.14.1 on CPU (8 -> 16 channels
    at 320 x 160, stride 2: ``free(): invalid next size``; tests/models/test_conv.py).
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        stride = self.stride
        if _pointwise_strided(self):
            x, stride = subsample(x, self.stride), (1, 1)
        if self.padding_mode != "zeros" or isinstance(self.padding, str) or not _autocast_bf16_cpu(x):
            # float32, other devices: what nn.Conv2d runs
            if stride == self.stride:
                return super().forward(x)
            return F.conv2d(x, self.weight, self.bias, stride, self.padding, self.dilation, self.groups)
        matmul = use_matmul(x, self.weight, stride, self.padding, self.dilation, self.groups)
        if not torch.is_grad_enabled():
            # inference under bfloat16 autocast: autocast's own convolution (all operands cast to
            # bfloat16), with the weight cast straight into the layout oneDNN runs it in
            xb = x.to(BF16)
            bb = None if self.bias is None else self.bias.to(BF16)
            with torch.autocast("cpu", enabled=False):
                if matmul:
                    return matmul_conv(xb, self.weight.to(BF16), bb, stride, self.padding, self.dilation)[0]
                return F.conv2d(xb, bf16_weight(self.weight, xb), bb, stride, self.padding, self.dilation, self.groups)
        if matmul:
            return _BF16MatmulConv.apply(x, self.weight, self.bias, stride, self.padding, self.dilation)
        return _BF16Conv.apply(x, self.weight, self.bias, stride, self.padding, self.dilation, self.groups)


__all__ = ["IM2COL_MAX_PIXELS", "MATMUL_MIN_COUT_PER_PIXEL", "Conv2d", "bf16_weight", "matmul_conv", "use_matmul", "weight_grad"]
