"""lovmm.allocator: with glibc tuned, a freed big tensor's pages are reused instead of faulted in again."""

from __future__ import annotations

import os
import platform
import subprocess
import sys
import textwrap

import pytest

from lovmm import allocator

GLIBC = platform.system() == "Linux" and platform.libc_ver()[0] == "glibc"

PROBE = textwrap.dedent(
    """
    import resource, sys
    import torch
    from lovmm import allocator
    print(allocator.tune(sys.argv[1]))
    n = (96 << 20) // 4  # 96 MB of float32, above glibc's largest mmap threshold (32 MB)
    def faults():
        return resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    x = torch.empty(2 * n); x.fill_(1.0); del x  # freed; y fits in its place
    f0 = faults()
    y = torch.empty(n); y.fill_(2.0)
    print(faults() - f0)
    """
)


def _probe(mode: str) -> tuple[str, int]:
    out = subprocess.run([sys.executable, "-c", PROBE, mode], capture_output=True, text=True, check=True,
                         env={**os.environ, "OMP_NUM_THREADS": "1"}).stdout.split()
    return out[0], int(out[1])


@pytest.mark.skipif(not GLIBC, reason="mallopt tuning needs glibc on Linux")
def test_tuned_allocator_reuses_freed_big_blocks():
    applied, tuned_faults = _probe("tuned")
    assert applied == "tuned"
    default_applied, default_faults = _probe("default")
    assert default_applied == "default"
    pages = (96 << 20) // 4096
    assert default_faults > pages // 2, "glibc's default should fault a fresh mmap in page by page"
    assert tuned_faults < pages // 20, f"tuned allocator still faulted {tuned_faults} pages for a reused block"


def test_bad_mode_is_one_clear_error(monkeypatch):
    monkeypatch.setenv("LOVMM_MALLOC", "jemalloc")
    with pytest.raises(ValueError, match="LOVMM_MALLOC='jemalloc'.*tuned, default"):
        allocator.mode_from_env()
    with pytest.raises(ValueError, match="tuned, default"):
        allocator.tune("fast")


def test_cli_reports_bad_malloc_env_in_one_line():
    env = {**os.environ, "LOVMM_MALLOC": "bogus"}
    proc = subprocess.run([sys.executable, "-m", "lovmm.cli", "plugins"], capture_output=True, text=True, env=env)
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "LOVMM_MALLOC='bogus'" in lines[0], proc.stderr
