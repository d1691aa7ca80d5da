"""lovmm.threads: the thread count follows what is running now, not the 1-minute load average."""

from __future__ import annotations

import pytest

from lovmm import threads


def _loadavg(load1: float, running: int) -> str:
    return f"{load1:.2f} 0.69 0.32 {running}/131 5999\n"


def test_idle_two_core_machine_after_a_burst_gets_both_cores():
    # a pip install just finished: the 1-minute load is still 1.03, but only the reader runs
    read = lambda: _loadavg(1.03, 1)  # noqa: E731
    busy = threads.busy_cores_now(read, sleep=lambda s: None)
    assert busy == 0.0
    assert threads.auto_threads(cpus=2, busy=busy) == 2


def test_one_busy_process_leaves_one_thread_on_two_cores():
    busy = threads.busy_cores_now(lambda: _loadavg(0.1, 2), sleep=lambda s: None)
    assert busy == 1.0
    assert threads.threads_for(2, busy) == 1
    assert threads.threads_for(16, busy) == 15
    assert threads.threads_for(2, 9.0) == 1  # oversubscribed: never below one


def test_a_task_runnable_for_one_reading_only_is_ignored():
    readings = iter([_loadavg(0.0, r) for r in (3, 1, 1, 1, 2)])
    waits = []
    busy = threads.busy_cores_now(lambda: next(readings), samples=5, interval_s=0.05, sleep=waits.append)
    assert busy == 0.0 and waits == [0.05] * 4


def test_runnable_field_parsing_and_unreadable_proc():
    assert threads.runnable_from_loadavg(_loadavg(0.5, 4)) == 3
    assert threads.runnable_from_loadavg("0.00 0.00 0.00 0/10 1") == 0
    with pytest.raises(ValueError, match="running/total"):
        threads.runnable_from_loadavg("garbage")

    def missing():
        raise FileNotFoundError("/proc/loadavg")

    assert threads.busy_cores_now(missing, sleep=lambda s: None) is None


def test_fallback_without_proc_counts_whole_busy_cores(monkeypatch):
    assert threads.busy_cores_fallback(lambda: (1.7, 0.0, 0.0)) == 1.0
    assert threads.busy_cores_fallback(lambda: (0.9, 0.0, 0.0)) == 0.0

    def no_loadavg():
        raise OSError("no load average")

    assert threads.busy_cores_fallback(no_loadavg) == 0.0
    # auto_threads uses the fallback when /proc cannot be read
    monkeypatch.setattr(threads, "busy_cores_now", lambda: None)
    monkeypatch.setattr(threads.os, "getloadavg", lambda: (1.2, 1.0, 1.0))
    assert threads.auto_threads(cpus=4) == 3


def test_thread_env_limits_openmp_and_keeps_the_rest(monkeypatch):
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    monkeypatch.delenv("MKL_NUM_THREADS", raising=False)
    monkeypatch.setenv("LOVMM_SOMETHING", "kept")
    env = threads.thread_env(3)
    assert env["OMP_NUM_THREADS"] == "3" and env["MKL_NUM_THREADS"] == "3" and env["LOVMM_SOMETHING"] == "kept"
    assert "OMP_NUM_THREADS" not in threads.thread_env(None)
