"""Keep freed host memory inside the process (glibc ``mallopt``), so big tensors stop page-faulting.

glibc's ``malloc`` serves every request above 32 MB (the most ``M_MMAP_THRESHOLD`` allows) with
a fresh ``mmap`` and hands it back to the kernel on ``free``. At the paper's 320 x 160 images a
training step at batch 8 makes and drops hundreds of such activations (8 x 64 x 320 x 160 floats
is 105 MB), so the kernel zero-fills every page again on first touch: ``benchmarks/model_speed.py``
measured 6.6 million minor page faults and 23 s of system time in a 29 s step. Tuned, the same
step takes about 13 s (see the closing note of issue 2 and ``benchmarks/results/``).

:func:`tune` sets, for this process and the workers it forks:

- ``M_MMAP_MAX = 0``: large blocks come from the heap, whose freed memory is reused;
- ``M_TRIM_THRESHOLD = -1``: the heap's free top is never handed back (mallopt(3): -1 disables
  trimming), so the next step finds its pages already mapped;
- ``M_TOP_PAD = 64 MiB``: the heap grows in steps of at least 64 MiB.

The cost: a process keeps the memory of its peak until it exits (training and evaluation runs
peak every step anyway, so their resident size is unchanged). Set
``LOVMM_MALLOC=default`` to leave glibc's defaults alone. On other C libraries (macOS, musl) or
platforms :func:`tune` does nothing and says so.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import platform

log = logging.getLogger(__name__)

# mallopt parameter numbers from glibc's <malloc.h>
M_TRIM_THRESHOLD = -1
M_TOP_PAD = -2
M_MMAP_MAX = -4
SETTINGS = {M_MMAP_MAX: 0, M_TRIM_THRESHOLD: -1, M_TOP_PAD: 2**26}  # -1: never trim (mallopt(3))
ENV = "LOVMM_MALLOC"
CHOICES = ("tuned", "default")

_applied: str | None = None  # what tune() did in this process


def mode_from_env() -> str:
    """``LOVMM_MALLOC``: 'tuned' (the default) or 'default'; anything else is one clear error."""
    value = os.environ.get(ENV, "tuned").strip().lower() or "tuned"
    if value not in CHOICES:
        raise ValueError(f"{ENV}={value!r} is not understood; use one of: {', '.join(CHOICES)}")
    return value


def tune(mode: str | None = None) -> str:
    """Apply the allocator settings once per process; returns what was done.

    'tuned' when the settings were applied (glibc), 'default' when ``mode`` (or ``LOVMM_MALLOC``)
    asked to leave glibc alone, 'unsupported' on a C library without ``mallopt``.
    """
    global _applied
    mode = mode or mode_from_env()
    if mode not in CHOICES:
        raise ValueError(f"allocator mode {mode!r} is not understood; use one of: {', '.join(CHOICES)}")
    if _applied is not None:
        return _applied
    if mode == "default":
        _applied = "default"
        return _applied
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        log.debug("allocator: %s / %s has no glibc mallopt; leaving the allocator alone",
                  platform.system(), platform.libc_ver()[0] or "unknown libc")
        _applied = "unsupported"
        return _applied
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    libc.mallopt.restype = ctypes.c_int
    failed = [param for param, value in SETTINGS.items() if libc.mallopt(param, value) != 1]
    if failed:  # glibc refused a value; report it rather than pretend
        log.warning("allocator: glibc mallopt refused parameter(s) %s; large tensors may page-fault", failed)
        _applied = "unsupported"
        return _applied
    log.debug("allocator: glibc keeps freed memory (mmap_max=0, no trimming, top_pad=64 MiB)")
    _applied = "tuned"
    return _applied
