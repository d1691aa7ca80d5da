"""Training-step and act() speed of the manipulation model on CPU, as JSON.

Paper configuration: 320 x 160 images, CLIP RN50 trunk and text tower with random weights
(pretrained: null), k = 36 rotations, crop c = 64, d = 3, SE(3) heads with d' = 24. Two model
configurations are measured, read from the project's config files: ``lovmm``
(configs/lovmm.yaml: feature crop, bottleneck blocks, SE(3) heads) and ``cliport``
(+ configs/baselines/cliport.yaml: CLIPort's architecture, input crop, no bottleneck, 3-DoF). Each (config, batch)
runs in its own process, so the reported peak memory (max RSS) belongs to that run alone.

    python benchmarks/model_speed.py                          # both configs, batch 1 and 8
    python benchmarks/model_speed.py --configs lovmm --batches 1 --repeats 2 --threads 2

Reference (issue 2; CLIPort's implementation on this kind of 2-core machine, random CLIP
weights, float32, batch 1): 75.8 s per training step, 27.6 s per act(), 14.5 GB peak memory.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from typing import Any

REFERENCE = {"cliport_step_s": 75.8, "cliport_act_s": 27.6, "cliport_peak_gb": 14.5, "transporter_step_s": 40.6}
MACHINE_GFLOPS = 42.0  # float32 on two threads (issue 2)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Each benchmarked configuration is the project's own config files, merged in order (so the
# numbers are those of `lovmm fit --config ...`), with every `pretrained:` set to null.
CONFIGS: dict[str, list[str]] = {
    "lovmm": ["configs/lovmm.yaml"],
    "cliport": ["configs/lovmm.yaml", "configs/baselines/cliport.yaml"],
}


def model_config(name: str, config_dir: str = ROOT) -> dict[str, Any]:
    """The ``model:`` section of a benchmarked configuration, with random CLIP weights."""
    from lovmm.config import merge_configs  # the merge `lovmm fit` does

    paths = [os.path.join(config_dir, f) for f in CONFIGS[name]]
    missing = [p for p in paths if not os.path.isfile(p)]
    if missing:
        raise FileNotFoundError(f"config file(s) {', '.join(missing)} not found; run from the lovmm checkout")
    model = merge_configs(paths)["model"]
    for part in ("spatial", "semantic", "text"):
        spec = model["stream"].get(part)
        if isinstance(spec, dict) and "pretrained" in spec:
            spec["pretrained"] = None  # the benchmark measures speed; the weights need not be real
    return model


def _batch(b: int, shape: tuple[int, int], k: int):
    import torch

    g = torch.Generator().manual_seed(0)
    h, w = shape
    img = torch.rand(b, 4, h, w, generator=g)
    img[:, 3] *= 0.1
    return {
        "pick_img": img,
        "place_img": img,  # one workspace: the agent reuses the frozen trunk's features
        "lang": ["pack all the red blocks to the brown box"] * b,
        "pick_px": torch.stack([torch.randint(0, h, (b,), generator=g), torch.randint(0, w, (b,), generator=g)], 1),
        "place_px": torch.stack([torch.randint(0, h, (b,), generator=g), torch.randint(0, w, (b,), generator=g)], 1),
        "place_yaw": torch.rand(b, generator=g) * 6.28,
        "place_roll": torch.zeros(b),
        "place_pitch": torch.zeros(b),
        "place_z": torch.zeros(b),
    }


def _cpu_s(r: resource.struct_rusage | None = None) -> float:
    """User + system CPU seconds of this process (now, or of a getrusage taken earlier)."""
    r = r or resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _rss_gb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6  # kB on Linux


def fft_flop_mapping() -> dict[Any, Any]:
    """FLOP formulas for the FFT ops (torch's FlopCounterMode counts none): 5 N log2 N per complex
    transform of N points, half that for a real one (the usual convention)."""
    import math

    import torch

    aten = torch.ops.aten

    def transform(shape: Any, dim: Any, complex_: bool) -> int:
        dims = [d % len(shape) for d in (dim if isinstance(dim, (list, tuple)) else [dim])]
        n = math.prod(shape[d] for d in dims)
        count = math.prod(shape) // max(n, 1)
        per = 5 * n * math.log2(max(n, 2))
        return int(count * (per if complex_ else per / 2))

    def r2c(x_shape, dim, *args, out_shape=None, **kwargs) -> int:
        return transform(x_shape, dim, False)

    def c2c(x_shape, dim, *args, out_shape=None, **kwargs) -> int:
        return transform(x_shape, dim, True)

    def c2r(x_shape, dim, *args, out_shape=None, **kwargs) -> int:
        return transform(out_shape, dim, False)  # the real output has the transform's full length

    return {aten._fft_r2c: r2c, aten._fft_c2c: c2c, aten._fft_c2r: c2r}


def sgemm_gflops(threads: int, n: int = 2048, repeats: int = 5) -> float:
    """This machine's float32 matrix-multiply rate on ``threads`` threads (an upper bound for convs)."""
    import torch

    torch.set_num_threads(threads)
    a, b = torch.randn(n, n), torch.randn(n, n)
    for _ in range(2):
        a @ b
    t = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * n**3 * repeats / (time.perf_counter() - t) / 1e9


def worker(config: str, batch: int, repeats: int, act_repeats: int, threads: int, flops: bool,
           correlation: str, channels_last: bool, precision: str = "32", malloc: str = "tuned") -> dict[str, Any]:
    """Measure one (config, batch) in this process."""
    import logging

    import numpy as np
    import torch

    from lovmm import allocator

    malloc_applied = allocator.tune(malloc)  # what `lovmm fit` does (lovmm.cli), unless --malloc default

    logging.getLogger("lovmm").setLevel(logging.ERROR)  # the random-init warning is expected here
    torch.set_num_threads(threads)
    from lovmm.data.episode import Observation
    from lovmm.geometry import IMAGE_SHAPE, default_bounds
    from lovmm.models.modules import LOVMMModule

    cfg = model_config(config)
    cfg.update(image_shape=tuple(IMAGE_SHAPE), correlation=correlation)
    model = LOVMMModule(**cfg)
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    model.log = lambda *a, **k: None  # no trainer attached: skip Lightning's logging
    opt = model.configure_optimizers()
    data = _batch(batch, IMAGE_SHAPE, 36)
    n_params = sum(p.numel() for p in model.parameters())
    n_trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)

    cpu_used: list[float] = []

    import contextlib

    def autocast():
        if precision == "bf16-mixed":  # what Lightning's precision="bf16-mixed" does on CPU
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    faults: list[int] = []
    sys_s: list[float] = []

    def step() -> float:
        r0, t = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        opt.zero_grad(set_to_none=True)
        with autocast():
            loss = model.training_step(data, 0)
        loss.backward()
        opt.step()
        wall = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu_used.append((_cpu_s(r1) - _cpu_s(r0)) / (wall * threads))
        faults.append(r1.ru_minflt - r0.ru_minflt)
        sys_s.append(r1.ru_stime - r0.ru_stime)
        return wall

    model.train()
    times = [step() for _ in range(repeats + 1)][1:]  # the first step warms up allocators and FFT plans
    share = statistics.median(cpu_used[1:])
    out: dict[str, Any] = {
        "config": config,
        "config_files": CONFIGS[config],
        "model": {k: v for k, v in cfg.items() if k != "image_shape"},
        "batch": batch,
        "threads": threads,
        "correlation": correlation,
        "channels_last": channels_last,
        "precision": precision,
        "malloc": malloc_applied,
        "params_M": round(n_params / 1e6, 2),
        "trainable_params_M": round(n_trainable / 1e6, 2),
        "step_s": round(statistics.median(times), 3),
        "step_s_all": [round(t, 3) for t in times],
        "steps_per_s": round(1.0 / statistics.median(times), 4),
        "s_per_sample": round(statistics.median(times) / batch, 3),
        # CPU time the process got / (wall time x threads): below ~0.9 other processes were
        # competing for the cores and wall times are inflated by roughly 1 / share
        "cpu_share": round(share, 3),
        "step_s_if_uncontended_est": round(statistics.median(times) * min(1.0, share / 0.95), 3),
        "loadavg_1min": round(os.getloadavg()[0], 2),
        # minor page faults and kernel time per timed step: high values mean the allocator hands
        # big tensors back to the kernel and gets them zero-filled again (see lovmm.allocator)
        "page_faults_per_step": int(statistics.median(faults[1:])),
        "sys_s_per_step": round(statistics.median(sys_s[1:]), 3),
    }
    if flops:
        from torch.utils.flop_counter import FlopCounterMode

        counter = FlopCounterMode(display=False, custom_mapping=fft_flop_mapping())
        with counter, autocast():
            loss = model.training_step(data, 0)
            loss.backward()
        opt.zero_grad(set_to_none=True)
        total = counter.get_total_flops()
        by_op = {str(k): v for k, v in counter.get_flop_counts().get("Global", {}).items()}
        fft = sum(v for k, v in by_op.items() if "_fft_" in k)
        conv = sum(v for k, v in by_op.items() if "convolution" in k)
        peak = sgemm_gflops(threads)
        out["step_gflop"] = round(total / 1e9, 1)
        out["step_gflop_conv"] = round(conv / 1e9, 1)
        out["step_gflop_fft"] = round(fft / 1e9, 2)
        out["step_gflop_other"] = round((total - conv - fft) / 1e9, 1)  # matmuls and the rest FlopCounterMode counts
        out["achieved_gflops"] = round(total / 1e9 / out["step_s"], 1)
        out["fraction_of_42_gflops"] = round(total / 1e9 / out["step_s"] / MACHINE_GFLOPS, 3)
        out["floor_s_at_42_gflops"] = round(total / 1e9 / MACHINE_GFLOPS, 2)
        out["machine_sgemm_gflops"] = round(peak, 1)  # measured here: 2048^3 float32 matmul on `threads` threads
        out["fraction_of_sgemm_peak"] = round(total / 1e9 / out["step_s"] / peak, 3)
    if act_repeats > 0 and batch == 1:
        rng = np.random.default_rng(0)
        obs = Observation(
            rng.integers(0, 255, (*IMAGE_SHAPE, 3), dtype=np.uint8),
            (rng.random(IMAGE_SHAPE) * 0.1).astype(np.float32),
            default_bounds(),
        )
        with autocast():
            model.act(obs, None, "pack all the red blocks to the brown box")  # warm-up
        acts, act_share = [], []
        for _ in range(act_repeats):
            t, c = time.perf_counter(), _cpu_s()
            with autocast():
                model.act(obs, None, "pack all the red blocks to the brown box")
            acts.append(time.perf_counter() - t)
            act_share.append((_cpu_s() - c) / (acts[-1] * threads))
        out["act_s"] = round(statistics.median(acts), 3)
        out["act_cpu_share"] = round(statistics.median(act_share), 3)
        out["act_s_if_uncontended_est"] = round(out["act_s"] * min(1.0, out["act_cpu_share"] / 0.95), 3)
        out["act_s_all"] = [round(t, 3) for t in acts]
    out["peak_rss_gb"] = round(_rss_gb(), 2)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--configs", default="lovmm,cliport", help="comma list of: " + ", ".join(CONFIGS))
    p.add_argument("--batches", default="1,8", help="comma list of batch sizes")
    p.add_argument("--runs", default=None,
                   help="explicit CONFIG:BATCH[:PRECISION] list, e.g. lovmm:1,lovmm:8,cliport:1,lovmm:1:bf16-mixed "
                        "(overrides --configs/--batches)")
    p.add_argument("--precision", default="32", choices=["32", "bf16-mixed"],
                   help="bf16-mixed: torch.autocast(cpu, bfloat16), for CPUs with AMX/AVX512-BF16")
    p.add_argument("--repeats", type=int, default=3, help="timed training steps per run (after one warm-up)")
    p.add_argument("--act-repeats", type=int, default=3, help="timed act() calls (batch-1 runs only)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--correlation", default="fft", choices=["fft", "conv"])
    p.add_argument("--channels-last", action="store_true", help="also store the weights channels_last (activations always are)")
    p.add_argument("--no-flops", action="store_true", help="skip the FlopCounterMode pass")
    p.add_argument("--malloc", default="tuned", choices=["tuned", "default"],
                   help="tuned: glibc keeps freed memory, as `lovmm fit` does (lovmm.allocator); default: glibc's defaults")
    p.add_argument("--worker", nargs=2, metavar=("CONFIG", "BATCH"), help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        res = worker(args.worker[0], int(args.worker[1]), args.repeats, args.act_repeats, args.threads,
                     not args.no_flops, args.correlation, args.channels_last, args.precision, args.malloc)
        print(json.dumps(res))
        return 0
    if args.runs:
        plan = []
        for item in args.runs.split(","):
            parts = item.split(":")
            plan.append((parts[0], int(parts[1]) if len(parts) > 1 else 1, parts[2] if len(parts) > 2 else args.precision))
    else:
        plan = [(c, int(b), args.precision) for c in args.configs.split(",") if c for b in args.batches.split(",") if b]
    unknown = sorted({c for c, _, _ in plan if c not in CONFIGS})
    if unknown:
        print(f"model_speed: error: unknown config(s) {', '.join(unknown)}; known: {', '.join(CONFIGS)}", file=sys.stderr)
        return 2
    runs = []
    for config, b, precision in plan:
        cmd = [sys.executable, os.path.abspath(__file__), "--worker", config, str(b), "--repeats", str(args.repeats),
               "--act-repeats", str(args.act_repeats), "--threads", str(args.threads),
               "--correlation", args.correlation, "--precision", precision, "--malloc", args.malloc]
        cmd += ["--channels-last"] * args.channels_last + ["--no-flops"] * args.no_flops
        print(f"model_speed: {config} batch {b} precision {precision} ...", file=sys.stderr, flush=True)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            print(proc.stderr[-2000:], file=sys.stderr)
            print(f"model_speed: error: the {config} batch {b} run failed", file=sys.stderr)
            return 1
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    summary: dict[str, Any] = {}
    for r in runs:
        tag = f"{r['config']}_b{r['batch']}" + ("_bf16" if r["precision"] == "bf16-mixed" else "") + (
            "_mallocdefault" if r.get("malloc") == "default" else "")
        summary[f"{tag}_step_speedup_vs_cliport_ref"] = round(REFERENCE["cliport_step_s"] / r["step_s"], 2)
        summary[f"{tag}_per_sample_speedup_vs_cliport_ref"] = round(REFERENCE["cliport_step_s"] / r["s_per_sample"], 2)
        summary[f"{tag}_step_speedup_if_uncontended_est"] = round(REFERENCE["cliport_step_s"] / r["step_s_if_uncontended_est"], 2)
        summary[f"{tag}_peak_rss_gb"] = r["peak_rss_gb"]
        if "act_s" in r:
            summary[f"{tag}_act_speedup_vs_cliport_ref"] = round(REFERENCE["cliport_act_s"] / r["act_s"], 2)
            summary[f"{tag}_act_speedup_if_uncontended_est"] = round(REFERENCE["cliport_act_s"] / r["act_s_if_uncontended_est"], 2)
    print(json.dumps({"reference": REFERENCE, "machine_gflops": MACHINE_GFLOPS, "runs": runs, "summary": summary}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
