"""Numerical precision of training and act(): ``"32"``, ``"bf16-mixed"`` or ``"auto"``.

``"bf16-mixed"`` is ``torch.autocast(device, bfloat16)``: convolutions and matrix products in
bfloat16, weights, optimiser state and losses in float32 (Lightning's ``precision="bf16-mixed"``
for training). ``"auto"`` resolves, when a run starts, to ``"bf16-mixed"`` on a CPU with AMX-BF16
(Intel Sapphire Rapids and later: ``amx_bf16`` in ``/proc/cpuinfo``), where it measured faster
than float32 at the paper's widths (``benchmarks/model_speed.py``, ``benchmarks/results/``),
and to ``"32"`` everywhere else (CPUs without it, GPUs: configs/trainer/gpu.yaml asks for
bf16 itself). The choice is logged.
"""

from __future__ import annotations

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
    """This machine's CPU: ``{"model": str | None, "flags": {flag: bool}, "source": ...}``.

    Read from ``/proc/cpuinfo`` ("model name" and "flags" of the first processor), else from
    ``lscpu`` ("Model name", "Flags"); ``source`` says which (``"none"`` when neither exists).
    """
    model, flags, source = None, None, "none"
    text = _cpuinfo_text()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip().lower()
        if key == "model name" and model is None:
            model = value.strip()
        elif key == "flags" and flags is None:
            flags = set(value.split())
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
    return {
        "model": model or platform.processor() or None,
        "flags": {f: f in flags for f in FLAGS},
        "source": source,
    }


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


def resolve_precision(precision: str, device_type: str = "cpu", what: str = "precision") -> str:
    """``"32"`` or ``"bf16-mixed"``: ``precision`` itself, or what ``"auto"`` means on ``device_type``."""
    p = check_precision(precision, what)
    if p != "auto":
        return p
    if device_type == "cpu" and has_amx_bf16():
        chosen, why = "bf16-mixed", f"the CPU ({cpu_info()['model']}) has AMX-BF16"
    elif device_type == "cpu":
        chosen, why = "32", f"the CPU ({cpu_info()['model']}) has no AMX-BF16"
    else:
        chosen, why = "32", f"it runs on {device_type}"
    log.info("%s auto -> %s: %s", what, chosen, why)
    return chosen


__all__ = ["FLAGS", "PRECISIONS", "check_precision", "cpu_info", "has_amx_bf16", "resolve_precision"]
