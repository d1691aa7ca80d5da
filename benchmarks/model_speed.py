"""Training-step and act() speed and peak memory of the manipulation model on CPU, like for like, as JSON.

What it measures: the paper configuration at 320 x 160 with random CLIP weights (pretrained: null;
the three frozen RN50 trunks share one random weight set, as they share the openai weights in
the real config), batch 1 by default, for each config in ``CONFIGS`` (the project's own config
files merged as ``lovmm fit`` merges them) and each precision: ``32`` (float32) and ``bf16-mixed``
(the training step inside ``torch.autocast("cpu", bfloat16)`` as Lightning's
``precision="bf16-mixed"``; act() in bfloat16 autocast). A training step is what ``lovmm fit``
does: the module's fused Adam (``configure_optimizers``), stepped inside the backward pass as
``lovmm fit`` does it in one process (``lovmm.models.optim``), the allocator tuning of
``lovmm.allocator`` (``--malloc default`` leaves glibc alone). Each (config, batch, precision)
runs in its own process, so its peak memory (max RSS) is its own.

Like for like: the script records the CPU model, its vendor, family and model number and its flags
(avx512f, amx_bf16, avx512_bf16; ``/proc/cpuinfo``, else ``lscpu``) and measures this machine's
float32 peak (a 2048^3 matrix product on the run's threads; bfloat16's too where the CPU has it
natively) before and after the runs. It prints ratios against the reference figures of
``benchmarks/reference_cliport.json`` (SPEC.md §6: CLIPort's own implementation, by CPU model) only
when this CPU's vendor, family and model are a reference's and its measured peak lies in that
reference's range (``match_reference``); anywhere else it says why and prints absolute figures only.
By default it times bfloat16 only where the CPU has it natively. Every step's FLOPs (FFTs included) are counted and divided by
the measured peak of its precision. The machine may be shared: ``cpu_share`` (CPU time the
run got / wall time x threads) below about 0.9 means other processes competed; label such runs
(``--label "shared machine"``). There, ``--threads 1`` and the CPU seconds per step and act()
(``step_cpu_s``, ``act_cpu_s``) say more than wall times, which then measure the other load.

    python benchmarks/model_speed.py --label quiet --out benchmarks/results/model_speed_quiet.json
    python benchmarks/model_speed.py --configs lovmm --precisions bf16-mixed --repeats 2
    python benchmarks/model_speed.py --runs lovmm:1:32,lovmm-lite:8:bf16-mixed
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from typing import Any

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
REFERENCE_FILE = os.path.join(ROOT, "benchmarks", "reference_cliport.json")
# Each benchmarked configuration is the project's own config files, merged in order (so the
# numbers are those of `lovmm fit --config ...`), with every `pretrained:` set to null.
CONFIGS: dict[str, list[str]] = {
    "lovmm": ["configs/lovmm.yaml"],
    "lovmm-lite": ["configs/lovmm-lite.yaml"],
    "cliport": ["configs/lovmm.yaml", "configs/baselines/cliport.yaml"],
    "transporter6dof": ["configs/lovmm.yaml", "configs/baselines/transporter6dof.yaml"],
}
DEFAULT_CONFIGS = ("lovmm", "lovmm-lite", "cliport")
PRECISIONS = ("32", "bf16-mixed")
# which reference model each config is compared with
REFERENCE_MODEL = {"lovmm": "cliport", "lovmm-lite": "cliport", "cliport": "cliport", "transporter6dof": "transporter"}
# issue 12's goals: speed-up of step and act() (fastest precision, batch 1) and peak memory
GOALS: dict[str, dict[str, float]] = {"lovmm": {"speedup": 10.0, "peak_gb_below": 6.0}, "lovmm-lite": {"speedup": 30.0}}
INSTRUCTION = "pack all the red blocks to the brown box"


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


def share_random_trunks(model: Any) -> int:
    """Let the frozen semantic trunks of f_pick, ψ and φ be one module, as they are with pretrained
    weights (``lovmm.models.streams.share_frozen_trunks``); returns how many streams share it."""
    streams = [model.pick.stream, model.place.query, model.place.key]
    sems = [s.semantic for s in streams if s.semantic is not None and getattr(s.semantic, "freeze", False)]
    sems = [s for s in sems if hasattr(s, "trunk")]
    for s in sems[1:]:
        if type(s) is type(sems[0]):
            s.trunk = sems[0].trunk
    return len(sems)


# --- the machine ---------------------------------------------------------------------------------


def matmul_gflops(threads: int, dtype: str = "float32", n: int = 2048, repeats: int = 5) -> float:
    """This machine's rate for an n^3 matrix product in ``dtype`` on ``threads`` threads (best of ``repeats``)."""
    import torch

    torch.set_num_threads(threads)
    dt = getattr(torch, dtype)
    a, b = torch.randn(n, n).to(dt), torch.randn(n, n).to(dt)
    for _ in range(2):
        a @ b
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        a @ b
        best = min(best, time.perf_counter() - t)
    return 2 * n**3 / best / 1e9


def native_bf16(flags: dict[str, bool]) -> bool:
    """Whether the CPU computes bfloat16 natively (AVX512-BF16 or AMX-BF16); elsewhere it is emulated, many times slower."""
    return bool(flags.get("avx512_bf16") or flags.get("amx_bf16"))


def machine(threads: int) -> dict[str, Any]:
    """CPU identity and flags, the measured float32 peak (and bfloat16's where the CPU has it natively), the load."""
    from lovmm.models.precision import cpu_info, resolve_precision

    info = cpu_info()
    return {
        "cpu_model": info["model"],
        "cpu_vendor": info.get("vendor"), "cpu_family": info.get("family"), "cpu_model_number": info.get("model_number"),
        "cpu_flags": info["flags"],
        "cpu_info_source": info["source"],
        "threads": threads,
        "cpu_count": os.cpu_count(),
        "fp32_matmul_gflops": round(matmul_gflops(threads, "float32"), 1),
        # six 2048^3 bfloat16 products take minutes where bfloat16 is emulated: measured only where it is native
        "bf16_matmul_gflops": round(matmul_gflops(threads, "bfloat16"), 1) if native_bf16(info["flags"]) else None,
        "loadavg_1min": round(os.getloadavg()[0], 2),
        "precision_auto_resolves_to": resolve_precision("auto", "cpu"),
    }


def load_reference(path: str = REFERENCE_FILE) -> dict[str, Any]:
    with open(path, encoding="utf-8") as f:
        return json.load(f)


PEAK_SLACK = (0.75, 1.25)  # the measured fp32 peak must lie in [0.75 low, 1.25 high] of the reference's range


def match_reference(mach: dict[str, Any], reference: dict[str, Any]) -> tuple[dict | None, str]:
    """The reference machine of this CPU model, or None; and why (one line).

    A reference matches by ``/proc/cpuinfo``'s vendor, CPU family and model (``model_number``
    null in the reference: any) and its flags, never by model name (two CPUs share "AMD EPYC");
    then this machine's measured fp32 matmul peak must lie in the reference's range (``PEAK_SLACK``),
    else there is no ratio: the same model under other conditions (a shared host, another memory
    system) is not the machine the reference ran on.
    """
    flags, ident = mach["cpu_flags"], (mach.get("cpu_vendor"), mach.get("cpu_family"), mach.get("cpu_model_number"))
    for m in reference.get("machines", []):
        rule = m.get("match")
        if not rule:
            continue
        if (rule.get("vendor"), rule.get("family")) != ident[:2]:
            continue
        if rule.get("model_number") is not None and rule["model_number"] != ident[2]:
            continue
        if not all(flags.get(f) for f in rule.get("flags", [])) or any(flags.get(f) for f in rule.get("flags_absent", [])):
            continue
        lo, hi = m.get("fp32_matmul_2048_gflops_2_threads", [0, float("inf")])
        peak = mach.get("fp32_matmul_gflops")
        if peak is None or not PEAK_SLACK[0] * lo <= peak <= PEAK_SLACK[1] * hi:
            return None, (f"this CPU ({mach['cpu_model']}, {ident[0]} family {ident[1]} model {ident[2]}) is the "
                          f"reference's '{m['name']}' model, but its fp32 matmul peak now is {peak} GFLOP/s against the "
                          f"reference's {lo}-{hi}: no ratio (rerun on a quiet machine)")
        return m, (f"this CPU ({mach['cpu_model']}, {ident[0]} family {ident[1]} model {ident[2]}, fp32 peak {peak} "
                   f"GFLOP/s) is the reference's '{m['name']}' ({m['measured']})")
    names = "; ".join(m["name"] for m in reference.get("machines", []))
    return None, (f"no reference figure was measured on this CPU model ({mach['cpu_model']}, {ident[0]} family "
                  f"{ident[1]} model {ident[2]}): absolute figures only; the references are: {names}")


# --- one run ----------------------------------------------------------------------------------------


def _batch(b: int, shape: tuple[int, int], k: int):
    import torch

    g = torch.Generator().manual_seed(0)
    h, w = shape
    img = torch.rand(b, 4, h, w, generator=g)
    img[:, 3] *= 0.1
    return {
        "pick_img": img,
        "place_img": img,  # one workspace: the agent reuses the frozen trunk's features
        "lang": [INSTRUCTION] * b,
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


def count_gflop(fn) -> dict[str, float]:
    """FLOPs of ``fn()`` (GFLOP): total, convolutions, FFTs, the rest (matmuls, ...)."""
    from torch.utils.flop_counter import FlopCounterMode

    counter = FlopCounterMode(display=False, custom_mapping=fft_flop_mapping())
    with counter:
        fn()
    total = counter.get_total_flops()
    by_op = {str(k): v for k, v in counter.get_flop_counts().get("Global", {}).items()}
    fft = sum(v for k, v in by_op.items() if "_fft_" in k)
    conv = sum(v for k, v in by_op.items() if "convolution" in k)
    return {"total": total / 1e9, "conv": conv / 1e9, "fft": fft / 1e9, "other": (total - conv - fft) / 1e9}


def worker(config: str, batch: int, repeats: int, act_repeats: int, threads: int, flops: bool,
           correlation: str, precision: str = "32", malloc: str = "tuned") -> dict[str, Any]:
    """Measure one (config, batch, precision) in this process."""
    import logging

    import numpy as np
    import torch

    from lovmm import allocator

    malloc_applied = allocator.tune(malloc)  # what `lovmm fit` does (lovmm.cli), unless --malloc default

    logging.getLogger("lovmm").setLevel(logging.ERROR)  # the random-init warning is expected here
    torch.set_num_threads(threads)
    from lovmm.core.observation import Observation
    from lovmm.geometry import IMAGE_SHAPE, default_bounds
    from lovmm.models.modules import LOVMMModule

    cfg = model_config(config)
    cfg.update(image_shape=tuple(IMAGE_SHAPE), correlation=correlation, precision=precision)
    model = LOVMMModule(**cfg)
    shared = share_random_trunks(model)
    model.log = lambda *a, **k: None  # no trainer attached: skip Lightning's logging
    opt = model.configure_optimizers()
    # what lovmm fit does in one process: every weight stepped inside the backward pass, f_pick's first
    hooks = model.install_step_in_backward(opt) if model.step_in_backward else None
    data = _batch(batch, IMAGE_SHAPE, 36)
    n_params = sum(p.numel() for p in model.parameters())
    n_trainable = sum(p.numel() for p in model.parameters() if p.requires_grad)

    def autocast():
        if precision == "bf16-mixed":  # what Lightning's precision="bf16-mixed" does on CPU
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def train_step() -> None:
        opt.zero_grad(set_to_none=True)
        with autocast():
            loss = model.training_step(data, 0)
        loss.backward()
        opt.step()  # with the hooks, every weight was updated inside backward() already

    cpu_used: list[float] = []
    cpu_s: list[float] = []
    faults: list[int] = []
    sys_s: list[float] = []

    def step() -> float:
        r0, t = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
        train_step()
        wall = time.perf_counter() - t
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu_s.append(_cpu_s(r1) - _cpu_s(r0))
        cpu_used.append(cpu_s[-1] / (wall * threads))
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
        "precision": precision,
        "malloc": malloc_applied,
        "step_in_backward": hooks is not None,
        "streams_sharing_one_frozen_trunk": shared,
        "params_M": round(n_params / 1e6, 2),
        "trainable_params_M": round(n_trainable / 1e6, 2),
        "step_s": round(statistics.median(times), 3),
        "step_s_all": [round(t, 3) for t in times],
        "s_per_sample": round(statistics.median(times) / batch, 3),
        # CPU time the process got / (wall time x threads): below ~0.9 other processes were
        # competing for the cores and wall times are inflated by roughly 1 / share
        "cpu_share": round(share, 3),
        "step_s_if_uncontended_est": round(statistics.median(times) * min(1.0, share / 0.95), 3),
        # CPU seconds per step: on one thread about the wall time the step takes on a quiet core
        # (the figure to compare on a shared machine; several threads add their waits to it)
        "step_cpu_s": round(min(cpu_s[1:] or cpu_s), 3),
        "loadavg_1min": round(os.getloadavg()[0], 2),
        # minor page faults and kernel time per timed step: high values mean the allocator hands
        # big tensors back to the kernel and gets them zero-filled again (see lovmm.allocator)
        "page_faults_per_step": int(statistics.median(faults[1:])),
        "sys_s_per_step": round(statistics.median(sys_s[1:]), 3),
    }
    if flops:
        g = count_gflop(train_step)
        out["step_gflop"] = round(g["total"], 1)
        out["step_gflop_conv"] = round(g["conv"], 1)
        out["step_gflop_fft"] = round(g["fft"], 2)
        out["step_gflop_other"] = round(g["other"], 1)  # matmuls and the rest FlopCounterMode counts
        out["step_achieved_gflops"] = round(g["total"] / out["step_s"], 1)
    if act_repeats > 0 and batch == 1:
        rng = np.random.default_rng(0)
        obs = Observation(
            rng.integers(0, 255, (*IMAGE_SHAPE, 3), dtype=np.uint8),
            (rng.random(IMAGE_SHAPE) * 0.1).astype(np.float32),
            default_bounds(),
        )
        model.act(obs, None, INSTRUCTION)  # warm-up (act() applies the model's precision itself)
        acts, act_share, act_cpu = [], [], []
        for _ in range(act_repeats):
            t, c = time.perf_counter(), _cpu_s()
            model.act(obs, None, INSTRUCTION)
            acts.append(time.perf_counter() - t)
            act_cpu.append(_cpu_s() - c)
            act_share.append(act_cpu[-1] / (acts[-1] * threads))
        out["act_s"] = round(statistics.median(acts), 3)
        out["act_cpu_share"] = round(statistics.median(act_share), 3)
        out["act_s_if_uncontended_est"] = round(out["act_s"] * min(1.0, out["act_cpu_share"] / 0.95), 3)
        out["act_s_all"] = [round(t, 3) for t in acts]
        out["act_cpu_s"] = round(min(act_cpu), 3)
        if flops:
            out["act_gflop"] = round(count_gflop(lambda: model.act(obs, None, INSTRUCTION))["total"], 1)
    out["peak_rss_gb"] = round(_rss_gb(), 2)
    return out


# --- summary -------------------------------------------------------------------------------------------


def _ratio(ref: float | None, ours: float | None) -> float | None:
    return round(ref / ours, 2) if ref and ours else None


def summarize(runs: list[dict[str, Any]], mach: dict[str, Any], ref_machine: dict | None, malloc: str) -> dict[str, Any]:
    """Per config and batch: both precisions side by side, the fastest, ratios and goals."""
    peaks = {"32": mach["fp32_matmul_gflops"], "bf16-mixed": mach["bf16_matmul_gflops"]}
    for r in runs:
        if "step_gflop" in r:
            peak = peaks[r["precision"]]
            r["fraction_of_measured_peak"] = None if not peak else round(r["step_gflop"] / r["step_s"] / peak, 3)
            r["fraction_of_measured_fp32_peak"] = round(r["step_gflop"] / r["step_s"] / peaks["32"], 3)
    key = "step_s" if malloc == "tuned" else "step_s_untuned_allocator"
    act_key = "act_s" if malloc == "tuned" else "act_s_untuned_allocator"
    out: dict[str, Any] = {}
    for config, batch in dict.fromkeys((r["config"], r["batch"]) for r in runs):
        mine = {r["precision"]: r for r in runs if r["config"] == config and r["batch"] == batch}
        s: dict[str, Any] = {p: {k: r.get(k) for k in ("step_s", "act_s", "step_cpu_s", "act_cpu_s", "peak_rss_gb",
                                                       "cpu_share", "step_gflop", "fraction_of_measured_peak",
                                                       "trainable_params_M")}
                             for p, r in mine.items()}
        fastest_step = min(mine, key=lambda p: mine[p]["step_s"])
        with_act = [p for p in mine if "act_s" in mine[p]]
        fastest_act = min(with_act, key=lambda p: mine[p]["act_s"]) if with_act else None
        s["fastest_step_precision"], s["fastest_act_precision"] = fastest_step, fastest_act
        ref = (ref_machine or {}).get(REFERENCE_MODEL[config], {})
        ref_step, ref_act = ref.get(key), ref.get(act_key)
        if ref_machine is not None and batch == 1:
            s["reference"] = {"model": REFERENCE_MODEL[config], "step_s": ref_step, "act_s": ref_act,
                              "peak_gb": ref.get("peak_gb"), "allocator": malloc}
            s["step_speedup"] = _ratio(ref_step, mine[fastest_step]["step_s"])
            s["step_speedup_fp32"] = _ratio(ref_step, mine["32"]["step_s"]) if "32" in mine else None
            if fastest_act:
                s["act_speedup"] = _ratio(ref_act, mine[fastest_act]["act_s"])
                s["act_speedup_fp32"] = _ratio(ref_act, mine["32"].get("act_s")) if "32" in mine else None
            goal = GOALS.get(config)
            if goal:
                met = {"speedup_at_least": goal["speedup"],
                       "step_met": bool(s["step_speedup"] and s["step_speedup"] >= goal["speedup"]),
                       "act_met": bool(s.get("act_speedup") and s["act_speedup"] >= goal["speedup"])}
                if "peak_gb_below" in goal:
                    auto = mach["precision_auto_resolves_to"]
                    peak = (mine.get(auto) or mine[fastest_step])["peak_rss_gb"]
                    met.update(peak_gb_below=goal["peak_gb_below"], peak_gb_in_default_precision=peak,
                               peak_met=peak < goal["peak_gb_below"])
                s["goals"] = met
        out[f"{config}_b{batch}"] = s
    return out


def _report_lines(summary: dict[str, Any], why: str) -> list[str]:
    lines = [f"model_speed: {why}"]
    for tag, s in summary.items():
        parts = []
        for p in PRECISIONS:
            if p in s:
                act = f", act {s[p]['act_s']} s" if s[p].get("act_s") is not None else ""
                parts.append(f"{p}: step {s[p]['step_s']} s{act}, peak {s[p]['peak_rss_gb']} GB")
        ratio = ""
        if "step_speedup" in s:
            ratio = (f" | vs reference: step {s['step_speedup']}x ({s['fastest_step_precision']}; fp32 {s['step_speedup_fp32']}x)"
                     f", act {s.get('act_speedup')}x ({s.get('fastest_act_precision')}; fp32 {s.get('act_speedup_fp32')}x)")
        lines.append(f"model_speed: {tag}: " + "; ".join(parts) + ratio)
        if "goals" in s:
            lines.append(f"model_speed: {tag} goals: {json.dumps(s['goals'])}")
    return lines


def _parse_plan(args: argparse.Namespace) -> list[tuple[str, int, str]]:
    if args.runs:
        plan = []
        for item in args.runs.split(","):
            parts = item.split(":")
            plan.append((parts[0], int(parts[1]) if len(parts) > 1 else 1, parts[2] if len(parts) > 2 else "32"))
        return plan
    return [(c, int(b), p) for c in args.configs.split(",") if c for b in args.batches.split(",") if b
            for p in args.precisions.split(",") if p]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--configs", default=",".join(DEFAULT_CONFIGS), help="comma list of: " + ", ".join(CONFIGS))
    p.add_argument("--batches", default="1", help="comma list of batch sizes")
    p.add_argument("--precisions", default=None,
                   help="comma list of: " + ", ".join(PRECISIONS) + " (default: both where the CPU has native bfloat16, "
                        "else 32: emulated bfloat16 is no help)")
    p.add_argument("--runs", default=None,
                   help="explicit CONFIG:BATCH[:PRECISION] list, e.g. lovmm:1,lovmm-lite:8:bf16-mixed (overrides the three above)")
    p.add_argument("--repeats", type=int, default=3, help="timed training steps per run (after one warm-up)")
    p.add_argument("--act-repeats", type=int, default=3, help="timed act() calls (batch-1 runs only)")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--correlation", default="fft", choices=["fft", "conv"])
    p.add_argument("--no-flops", action="store_true", help="skip the FlopCounterMode passes")
    p.add_argument("--malloc", default="tuned", choices=["tuned", "default"],
                   help="tuned: glibc keeps freed memory, as `lovmm fit` does (lovmm.allocator); default: glibc's defaults")
    p.add_argument("--reference", default=REFERENCE_FILE, help="reference figures by CPU model (JSON)")
    p.add_argument("--label", default="", help="what the machine was doing, e.g. 'quiet' or 'shared machine' (stored in the JSON)")
    p.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    p.add_argument("--worker", nargs=2, metavar=("CONFIG", "BATCH"), help=argparse.SUPPRESS)
    p.add_argument("--precision", default="32", choices=PRECISIONS, help=argparse.SUPPRESS)  # the worker's
    args = p.parse_args(argv)
    if args.worker:
        res = worker(args.worker[0], int(args.worker[1]), args.repeats, args.act_repeats, args.threads,
                     not args.no_flops, args.correlation, args.precision, args.malloc)
        print(json.dumps(res))
        return 0
    if args.precisions is None:
        from lovmm.models.precision import cpu_info

        args.precisions = ",".join(PRECISIONS) if native_bf16(cpu_info()["flags"]) else "32"
    try:
        plan = _parse_plan(args)
    except ValueError:
        print(f"model_speed: error: --runs items are CONFIG:BATCH[:PRECISION] with an integer batch, not {args.runs!r}",
              file=sys.stderr)
        return 2
    unknown = sorted({c for c, _, _ in plan if c not in CONFIGS})
    bad_prec = sorted({q for _, _, q in plan if q not in PRECISIONS})
    if unknown or bad_prec or not plan:
        what = (f"unknown config(s) {', '.join(unknown)}; known: {', '.join(CONFIGS)}" if unknown else
                f"unknown precision(s) {', '.join(bad_prec)}; known: {', '.join(PRECISIONS)}" if bad_prec else "nothing to run")
        print(f"model_speed: error: {what}", file=sys.stderr)
        return 2
    try:
        reference = load_reference(args.reference)
    except (OSError, ValueError) as exc:
        print(f"model_speed: error: cannot read the reference figures {args.reference}: {exc}", file=sys.stderr)
        return 2
    mach = machine(args.threads)
    ref_machine, why = match_reference(mach, reference)
    print(f"model_speed: {mach['cpu_model']}, flags {mach['cpu_flags']}, peak fp32 {mach['fp32_matmul_gflops']} / "
          f"bf16 {mach['bf16_matmul_gflops']} GFLOP/s on {args.threads} threads", file=sys.stderr, flush=True)
    runs = []
    for config, b, precision in plan:
        cmd = [sys.executable, os.path.abspath(__file__), "--worker", config, str(b), "--repeats", str(args.repeats),
               "--act-repeats", str(args.act_repeats), "--threads", str(args.threads),
               "--correlation", args.correlation, "--precision", precision, "--malloc", args.malloc]
        cmd += ["--no-flops"] * args.no_flops
        print(f"model_speed: {config} batch {b} precision {precision} ...", file=sys.stderr, flush=True)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            print(proc.stderr[-2000:], file=sys.stderr)
            print(f"model_speed: error: the {config} batch {b} precision {precision} run failed", file=sys.stderr)
            return 1
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    after = {k: v for k, v in machine(args.threads).items() if k.endswith(("gflops", "loadavg_1min"))}
    summary = summarize(runs, mach, ref_machine, args.malloc)
    result = {
        "label": args.label,
        "command": "python benchmarks/model_speed.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "machine": mach,
        "machine_after": after,
        "reference_file": os.path.relpath(args.reference, ROOT),
        "reference_machine": ref_machine,
        "reference_match": why,
        "runs": runs,
        "summary": summary,
    }
    for line in _report_lines(summary, why):
        print(line, file=sys.stderr)
    text = json.dumps(result, indent=2)
    print(text)
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
