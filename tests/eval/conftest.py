"""Helpers for the eval tests: hand-made result folders."""

from __future__ import annotations

from pathlib import Path

import pytest

from lovmm.core.atomic import atomic_write_json


def make_run(root: Path, name: str, method: str, n: int | None, nav: str, tsrs: dict[str, list[float]]) -> Path:
    """A result folder as `lovmm eval` writes it, with the given TSRs per task."""
    run = root / name
    atomic_write_json(run / "run.json", {"method": method, "n": n, "nav": nav, "split": "test", "checkpoint": "x"})
    for task, values in tsrs.items():
        for seed, tsr in enumerate(values):
            atomic_write_json(run / "episodes" / task / f"{seed:06d}.json", {"task": task, "seed": seed, "tsr": tsr})
    return run


@pytest.fixture
def make_result_run():
    return make_run
