"""How many intra-op threads torch should use here, and the environment for a subprocess limited to them.

Measured on this project's 2-core machines while other processes were busy (load ~9): the tiny
config's training step took 10-45 s with 2 intra-op threads and 0.5 s with 1; ``act()`` 0.5-4.5 s
against 0.05 s. Multi-threaded kernels spin-wait on preempted threads, so a process should not
run more threads than there are cores nobody else is using.

The decision reads what is running *now*: the number of runnable tasks the kernel reports in
``/proc/loadavg`` (field 4, ``running/total``), sampled a few times over ~0.2 s. The 1-minute
load average is not used where ``/proc`` exists: it stays near 1 for a minute after any
burst (a ``pip install`` that just finished), which on an idle 2-core machine used to pick one
thread. Platforms without ``/proc`` fall back to that load average (whole busy cores only).
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

LOADAVG = Path("/proc/loadavg")
SAMPLES = 5
SAMPLE_INTERVAL_S = 0.05


def usable_cpus() -> int:
    """The cores this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def runnable_from_loadavg(text: str) -> int:
    """Runnable tasks other than the reader, from the text of ``/proc/loadavg``.

    Field 4 is ``running/total`` scheduling entities; ``running`` counts the thread reading the
    file, so one is taken off. ``ValueError`` for text that is not in that format.
    """
    fields = text.split()
    if len(fields) < 4 or "/" not in fields[3]:
        raise ValueError(f"not /proc/loadavg text (no running/total field): {text.strip()!r}")
    running = int(fields[3].split("/", 1)[0])
    return max(0, running - 1)


def busy_cores_now(read: Callable[[], str] | None = None, samples: int = SAMPLES,
                   interval_s: float = SAMPLE_INTERVAL_S, sleep: Callable[[float], None] = time.sleep) -> float | None:
    """Cores other processes keep busy at present: the median runnable count over ``samples`` readings.

    The median drops a task that was runnable for one reading only (the shell that started us).
    ``read`` returns ``/proc/loadavg``'s text; None (the result) where it cannot be read.
    """
    read = read or LOADAVG.read_text
    counts = []
    for i in range(max(1, samples)):
        if i:
            sleep(interval_s)
        try:
            counts.append(runnable_from_loadavg(read()))
        except (OSError, ValueError):
            return None
    return float(statistics.median(counts))


def busy_cores_fallback(getloadavg: Callable[[], tuple[float, float, float]] | None = None) -> float:
    """Without ``/proc``: the whole cores the 1-minute load average says were busy (0 when unknown)."""
    try:
        return float(int((getloadavg or os.getloadavg)()[0]))
    except (AttributeError, OSError):
        return 0.0


def threads_for(cpus: int, busy: float) -> int:
    """Threads for a machine of ``cpus`` cores of which ``busy`` are taken: the free cores, at least 1."""
    return max(1, int(cpus) - int(round(busy)))


def auto_threads(cpus: int | None = None, busy: float | None = None) -> int:
    """Intra-op threads for torch: one per core nothing else is running on now (at least 1).

    ``cpus``/``busy`` override the readings (tests, callers that know better).
    """
    if busy is None:
        busy = busy_cores_now()
        if busy is None:
            busy = busy_cores_fallback()
    return threads_for(usable_cpus() if cpus is None else cpus, busy)


def thread_env(threads: int | None) -> dict[str, str]:
    """The environment for a subprocess (``lovmm fit``) limited to ``threads`` intra-op threads."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    if threads:
        for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, str(int(threads)))
    return env
