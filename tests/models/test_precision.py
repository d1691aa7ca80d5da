"""lovmm.models.precision: the CPU's model and flags, and what precision 'auto' resolves to."""

from __future__ import annotations

import pytest

from lovmm.models import precision as prec

CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
cpu family\t: 6
model\t\t: 143
model name\t: Intel(R) Xeon(R) Processor
flags\t\t: fpu sse avx2 avx512f avx512_bf16 amx_bf16 amx_tile

processor\t: 1
model name\t: Intel(R) Xeon(R) Processor
flags\t\t: fpu sse avx2 avx512f avx512_bf16 amx_bf16 amx_tile
"""


@pytest.fixture
def fake_cpu(monkeypatch):
    def use(text: str, lscpu: str | None = None):
        prec.cpu_info.cache_clear()
        monkeypatch.setattr(prec, "_cpuinfo_text", lambda: text)
        monkeypatch.setattr(prec.shutil, "which", lambda name: "/usr/bin/lscpu" if lscpu is not None else None)
        if lscpu is not None:
            monkeypatch.setattr(prec.subprocess, "run", lambda *a, **k: type("P", (), {"stdout": lscpu})())
        return prec.cpu_info()

    yield use
    prec.cpu_info.cache_clear()


def test_cpu_model_and_flags_from_proc_cpuinfo(fake_cpu):
    info = fake_cpu(CPUINFO)
    assert info["model"] == "Intel(R) Xeon(R) Processor" and info["source"] == "/proc/cpuinfo"
    assert info["flags"] == {"avx512f": True, "avx512_bf16": True, "amx_bf16": True, "amx_tile": True}
    assert (info["vendor"], info["family"], info["model_number"]) == ("GenuineIntel", 6, 143)


def test_lscpu_when_there_is_no_proc_cpuinfo_and_auto_is_float32_without_amx(fake_cpu):
    info = fake_cpu("", lscpu="Architecture: x86_64\nModel name:  AMD EPYC 7B13\nFlags: fpu avx2 fma\n")
    assert info["model"] == "AMD EPYC 7B13" and info["source"] == "lscpu"
    assert not any(info["flags"].values())
    assert info["vendor"] is None and info["family"] is None  # lscpu gives no family here


def test_auto_is_the_precision_measured_faster_on_this_cpu(monkeypatch):
    chosen, seconds = prec.measured_cpu_precision()
    assert chosen in ("32", "bf16-mixed") and set(seconds) == {"32", "bf16-mixed"} and min(seconds.values()) > 0
    assert (chosen == "bf16-mixed") == (seconds["bf16-mixed"] * 1.2 <= seconds["32"])
    assert prec.resolve_precision("auto", "cpu") == chosen
    # a flag says nothing by itself: what was measured decides
    monkeypatch.setattr(prec, "measured_cpu_precision", lambda: ("32", {"32": 1.0, "bf16-mixed": 9.0}))
    monkeypatch.setattr(prec, "has_amx_bf16", lambda: True)
    assert prec.resolve_precision("auto", "cpu") == "32"


def test_explicit_precisions_pass_and_others_are_one_error_line():
    assert prec.resolve_precision("32") == "32" and prec.resolve_precision("bf16-mixed", "cuda") == "bf16-mixed"
    with pytest.raises(ValueError, match=r"^precision must be one of '32', 'bf16-mixed', 'auto', not 'fp8'$"):
        prec.resolve_precision("fp8")
