"""benchmarks/model_speed.py's FLOP accounting: FFTs are counted (torch's FlopCounterMode counts none)."""

from __future__ import annotations

import math

import torch
from torch.utils.flop_counter import FlopCounterMode


def test_fft_flops_are_counted(load_benchmark):
    ms = load_benchmark("model_speed")
    x = torch.randn(3, 16, 8)
    counter = FlopCounterMode(display=False, custom_mapping=ms.fft_flop_mapping())
    with counter:
        spec = torch.fft.rfft2(x)
        torch.fft.irfft2(spec, s=(16, 8))
    n = 16 * 8
    real = 3 * 2.5 * n * math.log2(n)  # one real transform of each of the 3 images, each way
    total = counter.get_total_flops()
    assert total >= 2 * real * 0.99
    plain = FlopCounterMode(display=False)
    with plain:
        torch.fft.irfft2(torch.fft.rfft2(x), s=(16, 8))
    assert plain.get_total_flops() == 0  # what the benchmark would miss without the mapping


def test_model_config_reads_the_project_configs(load_benchmark):
    ms = load_benchmark("model_speed")
    cfg = ms.model_config("cliport")
    assert cfg["crop"]["name"] == "input" and cfg.get("se3") is None
    assert cfg["stream"]["semantic"]["pretrained"] is None
