"""Rotation and correlation conventions of the place head agree with the data labels."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from model_fixtures import tiny_bounds

from lovmm import geometry
from lovmm.data.episode import step_to_sample
from lovmm.models.crops import rotated_crops
from lovmm.models.heads import correlate_conv, correlate_fft, window_correlation
from lovmm.models.streams import unravel_place
from lovmm.registry import CROPS


def template(dr: torch.Tensor, dc: torch.Tensor) -> torch.Tensor:
    """An asymmetric pattern (three blobs of different sizes) around offset (0, 0), 2 channels."""
    def blob(r0: float, c0: float, s: float) -> torch.Tensor:
        return torch.exp(-((dr - r0) ** 2 + (dc - c0) ** 2) / (2 * s * s))

    return torch.stack([blob(0, 0, 1.5) + blob(5, 0, 1.2), blob(0, 3, 1.0) - 0.5 * blob(-3, -2, 1.0)])


def rotated_scene(shape: tuple[int, int], center: tuple[int, int], yaw: float) -> torch.Tensor:
    """The template placed at ``center`` rotated by ``yaw`` (rows = x, cols = y, CCW x -> y)."""
    rows, cols = torch.meshgrid(torch.arange(shape[0]).double(), torch.arange(shape[1]).double(), indexing="ij")
    dr, dc = rows - center[0], cols - center[1]
    # the scene point at offset δ shows the template at R(-yaw) δ
    c, s = math.cos(yaw), math.sin(yaw)
    return template(c * dr + s * dc, -s * dr + c * dc).float()


def label_from_episode(pick_xyz, place_xyz, pick_yaw: float, place_yaw: float, k: int, shape):
    """place_px and place_yaw bin exactly as episode.step_to_sample computes them."""
    b = tiny_bounds(shape)
    h, w = shape
    data = {
        "pick_pose": np.array([[*pick_xyz, *geometry.quat_from_euler(0, 0, pick_yaw)]]),
        "place_pose": np.array([[*place_xyz, *geometry.quat_from_euler(0, 0, place_yaw)]]),
        "pick_bounds": b[None], "place_bounds": b[None],
        "pick_color": np.zeros((1, h, w, 3), np.uint8), "pick_height": np.zeros((1, h, w), np.float32),
        "place_color": np.zeros((1, h, w, 3), np.uint8), "place_height": np.zeros((1, h, w), np.float32),
        "lang": np.array(["x"]), "meta_json": np.array(json.dumps({"task": "t"})),
    }
    s = step_to_sample(data, 0, n_rotations=k)
    return tuple(s["pick_px"]), tuple(s["place_px"]), geometry.yaw_to_bin(float(s["place_yaw"]), k)


@pytest.mark.parametrize("correlate", [correlate_fft, correlate_conv])
@pytest.mark.parametrize("place_bin", [0, 5, 9, 21])
def test_transport_peaks_at_label_pixel_and_bin(correlate, place_bin: int) -> None:
    """An object picked at yaw 0.3 and placed rotated by bin_to_yaw(i) relative to it: the
    correlation of the rotated feature-crop kernels with the place features peaks at the label
    step_to_sample gives (place pixel, bin i)."""
    k, c, shape = 36, 24, (64, 48)
    b = tiny_bounds(shape)
    pick_yaw = 0.3
    rel = geometry.bin_to_yaw(place_bin, k)
    pick_px0, place_px0 = (20, 15), (40, 30)
    pick_xyz = geometry.pixel_to_xyz(pick_px0, 0.0, b)
    place_xyz = geometry.pixel_to_xyz(place_px0, 0.0, b)
    pick_px, place_px, label_bin = label_from_episode(pick_xyz, place_xyz, pick_yaw, pick_yaw + rel, k, shape)
    assert (pick_px, place_px, label_bin) == (pick_px0, place_px0, place_bin)
    # pick image: object at its pick yaw; place image: the same object turned by rel more
    query_map = rotated_scene(shape, pick_px, pick_yaw)[None]
    key_map = rotated_scene(shape, place_px, pick_yaw + rel)[None]
    kernels = rotated_crops(query_map, torch.tensor([pick_px]), k, c)
    rot, px = unravel_place(correlate(kernels, key_map))
    assert tuple(px[0].tolist()) == place_px
    assert int(rot[0]) == label_bin


def test_rotation_bin_direction_quarter_turn() -> None:
    """Bin k/4 of a crop is the window turned by +90 deg (x toward y): exact pixel check."""
    x = torch.zeros(1, 1, 9, 9)
    x[0, 0, 4, 4] = 1.0
    x[0, 0, 6, 4] = 2.0  # two pixels along +x (rows) from the centre
    crops = rotated_crops(x, torch.tensor([[4, 4]]), 4, 5)  # (1, 4, 1, 5, 5), centre at index 2
    assert crops[0, 0, 0, 4, 2] == 2.0  # bin 0: unchanged
    # the kernel of bin θ must match the object turned by θ: +x turned by +90 deg is +y (cols)
    assert torch.isclose(crops[0, 1, 0, 2, 4], torch.tensor(2.0))
    assert torch.isclose(crops[0, 2, 0, 0, 2], torch.tensor(2.0))  # 180 deg: -x
    assert torch.isclose(crops[0, 3, 0, 2, 0], torch.tensor(2.0))  # 270 deg: -y


def test_input_crop_matches_feature_crop_for_a_pointwise_query_net() -> None:
    """With a per-pixel query net, cropping the input or the features gives the same kernels."""
    image = torch.rand(2, 4, 40, 24)
    pick = torch.tensor([[10, 5], [39, 23]])
    conv = torch.nn.Conv2d(4, 3, 1)

    def query_fn(img, emb):
        return conv(img)

    lang = torch.zeros(2, 1)
    a = CROPS.build("feature")(query_fn, image, lang, pick, 8, 12)
    # the input crop pads outside with zeros, where conv(0) = bias: compare inside only
    inside = rotated_crops(torch.ones(2, 1, 40, 24), pick, 8, 12) > 0.999
    b = CROPS.build("input")(query_fn, image, lang, pick, 8, 12)
    assert torch.allclose(a.masked_select(inside), b.masked_select(inside), atol=1e-5)


@pytest.mark.parametrize("c", [7, 8])
def test_fft_correlation_equals_direct_convolution(c: int) -> None:
    q = torch.randn(2, 3, 4, c, c, dtype=torch.float64)
    key = torch.randn(2, 4, 20, 13, dtype=torch.float64)
    fft, conv = correlate_fft(q, key), correlate_conv(q, key)
    # an independent reference: explicit sums over the kernel, with zero padding
    ref = torch.zeros(2, 3, 20, 13, dtype=torch.float64)
    lo = c // 2
    pad = torch.nn.functional.pad(key, (lo, c, lo, c))
    for i in range(c):
        for j in range(c):
            ref += torch.einsum("bkd,bduv->bkuv", q[:, :, :, i, j], pad[:, :, i : i + 20, j : j + 13])
    assert torch.allclose(conv, ref, atol=1e-8)
    assert torch.allclose(fft, ref, atol=1e-8)


def test_window_correlation_reads_the_full_correlation_per_channel() -> None:
    q = torch.randn(2, 3, 4, 8, 8, dtype=torch.float64)
    key = torch.randn(2, 4, 20, 12, dtype=torch.float64)
    centers = torch.tensor([[0, 11], [10, 5]])
    win = window_correlation(q, key, centers, 5)  # (B, r, C, 5, 5)
    for ch in range(4):
        # the full correlation over a canvas 2 pixels larger (window cells may leave the image)
        fpad = correlate_conv(q[:, :, ch : ch + 1], torch.nn.functional.pad(key[:, ch : ch + 1], (2, 2, 2, 2)))
        for bi in range(2):
            u, v = centers[bi].tolist()
            assert torch.allclose(win[bi, :, ch], fpad[bi, :, u : u + 5, v : v + 5], atol=1e-8)
