"""benchmarks/model_speed.py: FLOP accounting, the configs it runs, the reference matched by CPU model."""

from __future__ import annotations

import math

import pytest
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


def test_model_configs_read_the_project_configs(load_benchmark):
    ms = load_benchmark("model_speed")
    cfg = ms.model_config("cliport")
    assert cfg["crop"]["name"] == "input" and cfg.get("se3") is None
    assert cfg["stream"]["semantic"]["pretrained"] is None and cfg["stream"]["text"]["pretrained"] is None
    assert ms.model_config("lovmm")["stream"]["spatial"]["widths"] == [64, 128, 256, 512, 1024]
    assert "widths" not in ms.model_config("lovmm-lite")["stream"]["spatial"]  # the encoders' slim defaults
    assert set(ms.DEFAULT_CONFIGS) == {"lovmm", "lovmm-lite", "cliport"}


def _mach(vendor, family, model, flags, peak, name="x"):
    return {"cpu_model": name, "cpu_vendor": vendor, "cpu_family": family, "cpu_model_number": model,
            "cpu_flags": flags, "fp32_matmul_gflops": peak}


XEON_AMX = {"avx512f": True, "amx_bf16": True, "avx512_bf16": True}


def test_a_reference_matches_by_vendor_family_and_model_and_the_measured_peak(load_benchmark):
    ms = load_benchmark("model_speed")
    ref = ms.load_reference()
    # this EPYC (family 25 model 1) at its quiet peak is the 2026-12-23 column
    m, why = ms.match_reference(_mach("AuthenticAMD", 25, 1, {"avx512f": False}, 170.0, "AMD EPYC"), ref)
    assert m["measured"] == "2026-12-23" and m["cliport"]["step_s_untuned_allocator"] == 54.9
    assert m["cliport"]["act_s_untuned_allocator"] == 17.4 and "family 25 model 1" in why
    # the same model name with another family/model is another machine, and the 2026-12-14 column matches nothing
    none, why = ms.match_reference(_mach("AuthenticAMD", 23, 49, {"avx512f": False}, 42.0, "AMD EPYC"), ref)
    assert none is None and "no reference figure was measured on this CPU model" in why
    # the right model, but a peak far below the reference's: no ratio
    none, why = ms.match_reference(_mach("AuthenticAMD", 25, 1, {"avx512f": False}, 40.0, "AMD EPYC"), ref)
    assert none is None and "no ratio" in why
    # the Xeon column: Intel family 6 with AMX-BF16 at its peak; without AMX, or at another peak, nothing
    xeon, _ = ms.match_reference(_mach("GenuineIntel", 6, 143, XEON_AMX, 250.0), ref)
    assert xeon["cliport"]["step_s"] == 46.7 and xeon["cliport"]["act_s"] == 16.9 and xeon["cliport"]["peak_gb"] == 14.4
    assert xeon["transporter"] == {"step_s": 28.4, "act_s": 9.7, "peak_gb": 7.3}
    assert ms.match_reference(_mach("GenuineIntel", 6, 143, {"avx512f": True}, 250.0), ref)[0] is None
    assert ms.match_reference(_mach("GenuineIntel", 6, 143, XEON_AMX, 90.0), ref)[0] is None


def test_bf16_is_measured_only_where_the_cpu_has_it(load_benchmark):
    ms = load_benchmark("model_speed")
    assert ms.native_bf16({"amx_bf16": True}) and ms.native_bf16({"avx512_bf16": True})
    assert not ms.native_bf16({"avx512f": True, "amx_bf16": False, "avx512_bf16": False})


def _run(config, precision, step, act, peak):
    return {"config": config, "batch": 1, "precision": precision, "step_s": step, "act_s": act, "peak_rss_gb": peak,
            "cpu_share": 1.0, "step_gflop": 100.0, "trainable_params_M": 1.0}


def test_summary_ratios_goals_and_no_ratio_without_a_reference(load_benchmark):
    ms = load_benchmark("model_speed")
    mach = {"fp32_matmul_gflops": 250.0, "bf16_matmul_gflops": 1250.0, "precision_auto_resolves_to": "bf16-mixed"}
    runs = [_run("lovmm", "32", 9.34, 3.38, 5.0), _run("lovmm", "bf16-mixed", 4.67, 1.0, 5.5),
            _run("lovmm-lite", "32", 2.0, 0.7, 3.0), _run("lovmm-lite", "bf16-mixed", 1.0, 0.5, 3.0)]
    ref, _ = ms.match_reference(_mach("GenuineIntel", 6, 143, XEON_AMX, 250.0), ms.load_reference())
    s = ms.summarize([dict(r) for r in runs], mach, ref, "tuned")
    lov = s["lovmm_b1"]
    assert lov["fastest_step_precision"] == "bf16-mixed" and lov["step_speedup"] == 10.0
    assert lov["step_speedup_fp32"] == 5.0 and lov["act_speedup"] == 16.9
    assert lov["goals"] == {"speedup_at_least": 10.0, "step_met": True, "act_met": True, "peak_gb_below": 6.0,
                            "peak_gb_in_default_precision": 5.5, "peak_met": True}
    lite = s["lovmm-lite_b1"]
    assert lite["goals"]["step_met"] is True and lite["goals"]["act_met"] is True  # 46.7x, 33.8x
    runs_out = [dict(r) for r in runs]
    ms.summarize(runs_out, mach, None, "tuned")
    assert runs_out[1]["fraction_of_measured_peak"] == pytest.approx(100 / 4.67 / 1250, abs=1e-3)
    no_ref = ms.summarize([dict(r) for r in runs], mach, None, "tuned")
    assert "step_speedup" not in no_ref["lovmm_b1"] and "goals" not in no_ref["lovmm_b1"]


def test_bad_run_lists_are_one_error_line(load_benchmark, capsys):
    ms = load_benchmark("model_speed")
    assert ms.main(["--runs", "lovmm:one"]) == 2
    assert ms.main(["--runs", "resnet:1"]) == 2
    assert ms.main(["--configs", "lovmm", "--precisions", "fp8"]) == 2
    lines = [ln for ln in capsys.readouterr().err.splitlines() if ln]
    assert len(lines) == 3 and all(ln.startswith("model_speed: error: ") for ln in lines)
    assert "CONFIG:BATCH[:PRECISION]" in lines[0] and "unknown config(s) resnet" in lines[1] and "fp8" in lines[2]


def test_machine_peaks_are_measured(load_benchmark):
    ms = load_benchmark("model_speed")
    assert ms.matmul_gflops(1, "float32", n=128, repeats=2) > 0
    assert ms.matmul_gflops(1, "bfloat16", n=128, repeats=2) > 0
