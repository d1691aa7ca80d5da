"""Numerical precision of training and act(): ``"32"``, ``"bf16-mixed"`` or ``"auto"``.

``"bf16-mixed"`` is ``torch.autocast(device, bfloat16)``: convolutions and matrix products in
bfloat16, weights, optimiser state and losses in float32 (Lightning's ``precision="bf16-mixed"``
for training). ``"auto"`` resolves, when a run starts, to the faster of the two on this CPU,
measured (``measured_cpu_precision``: bfloat16 is several times faster on AMX-BF16 CPUs and many
times slower on CPUs that only emulate it, e.g. AVX2 EPYCs), never assumed from a flag; on a GPU
to ``"32"`` (configs/trainer/gpu.yaml asks for bf16 itself). The choice and its timings are logged.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import platform
import shutil
import subprocess

log = logging.getLogger(__name__)

PRECISIONS = ("32", "bf16-mixed", "auto")
# CPU features that matter for bfloat16 speed
FLAGS = ("avx512f", "avx512_bf16", "amx_bf16", "amx_tile")


def _cpuinfo_text() -> str:
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            return f.read()
    except OSError:
        return ""


@functools.lru_cache(maxsize=1)
def cpu_info() -> dict:
    """This machine's CPU: ``{"model": str | None, "flags": {flag: bool}, "source": ..., "vendor",
    "family", "model_number"}``.

    Read from ``/proc/cpuinfo`` ("model name" and "flags" of the first processor), else from
    ``lscpu`` ("Model name", "Flags"); ``source`` says which (``"none"`` when neither exists).
    """
    model, flags, source = None, None, "none"
    ids: dict[str, str] = {}
    text = _cpuinfo_text()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key == "model name" and model is None:
            model = value.strip()
        elif key == "flags" and flags is None:
            flags = set(value.split())
        elif key in ("vendor_id", "cpu family", "model") and key not in ids:
            ids[key] = value.strip()
    if model is not None or flags is not None:
        source = "/proc/cpuinfo"
    elif shutil.which("lscpu"):
        try:
            out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10, check=False).stdout
        except (OSError, subprocess.SubprocessError):
            out = ""
        for line in out.splitlines():
            key, _, value = line.partition(":")
            if key.strip().lower() == "model name":
                model = value.strip()
            elif key.strip().lower() == "flags":
                flags = set(value.split())
        if model is not None or flags is not None:
            source = "lscpu"
    flags = flags or set()

    def number(key: str) -> int | None:
        return int(ids[key]) if ids.get(key, "").isdigit() else None

    return {
        "model": model or platform.processor() or None,
        "flags": {f: f in flags for f in FLAGS},
        "source": source,
        # what identifies a CPU model (two CPUs can share a model name): /proc/cpuinfo's
        # vendor_id, cpu family and model (None where it does not say)
        "vendor": ids.get("vendor_id") or None, "family": number("cpu family"), "model_number": number("model"),
    }


def cpu_label(info: dict | None = None) -> str:
    """One line naming this CPU as a benchmark should: the model name with ``/proc/cpuinfo``'s family
    and model numbers (two CPUs can share a model name: "AMD EPYC" is Zen 3 at family 25 model 1 and
    Zen 5 at family 26 model 2, and their CPU minutes buy very different work), e.g.
    ``"AMD EPYC (family 26, model 2)"``; ``"unknown CPU"`` where nothing says."""
    info = cpu_info() if info is None else info
    name = info.get("model") or "unknown CPU"
    fam, num = info.get("family"), info.get("model_number")
    return name if fam is None or num is None else f"{name} (family {fam}, model {num})"


def has_amx_bf16() -> bool:
    """Whether this CPU has AMX-BF16 tiles (and torch can use oneDNN for them)."""
    import torch

    return bool(cpu_info()["flags"].get("amx_bf16")) and torch.backends.mkldnn.is_available()


def check_precision(precision: str, what: str = "precision") -> str:
    """``precision`` as a string if it is one of :data:`PRECISIONS`, else one clear ValueError."""
    p = str(precision)
    if p not in PRECISIONS:
        raise ValueError(f"{what} must be one of {', '.join(map(repr, PRECISIONS))}, not {precision!r}")
    return p


@functools.lru_cache(maxsize=1)
def measured_cpu_precision() -> tuple[str, dict[str, float]]:
    """The faster precision of this CPU for the models' work, measured now (once per process).

    A 3 x 3 convolution of a 32-channel 64 x 32 feature map (the kind of layer the streams are made
    of), best of three in float32 and in bfloat16 autocast on this process's threads. bfloat16 wins
    only where it is at least 1.2x faster: CPUs without native bfloat16 (AVX2-only ones) emulate it
    many times slower, and AMX-BF16 CPUs run it several times faster.
    """
    import time

    import torch

    x = torch.randn(1, 32, 64, 32)
    conv = torch.nn.Conv2d(32, 32, 3, padding=1)

    def best(bf16: bool) -> float:
        ctx = torch.autocast("cpu", dtype=torch.bfloat16) if bf16 else contextlib.nullcontext()
        times = []
        with torch.no_grad(), ctx:
            conv(x)
            for _ in range(3):
                t0 = time.perf_counter()
                conv(x)
                times.append(time.perf_counter() - t0)
        return min(times)

    seconds = {"32": best(False), "bf16-mixed": best(True)}
    chosen = "bf16-mixed" if seconds["bf16-mixed"] * 1.2 <= seconds["32"] else "32"
    return chosen, seconds


def resolve_precision(precision: str, device_type: str = "cpu", what: str = "precision") -> str:
    """``"32"`` or ``"bf16-mixed"``: ``precision`` itself, or what ``"auto"`` means on ``device_type``
    (on a CPU: the faster of the two, measured on it, :func:`measured_cpu_precision`)."""
    p = check_precision(precision, what)
    if p != "auto":
        return p
    if device_type == "cpu":
        chosen, seconds = measured_cpu_precision()
        why = f"measured on this CPU ({cpu_info()['model']}), seconds per convolution: " + ", ".join(
            f"{k} {v:.4f}" for k, v in seconds.items())
    else:
        chosen, why = "32", f"it runs on {device_type}"
    log.info("%s auto -> %s: %s", what, chosen, why)
    return chosen


__all__ = ["FLAGS", "PRECISIONS", "check_precision", "cpu_info", "cpu_label", "has_amx_bf16", "measured_cpu_precision",
           "resolve_precision"]
