"""Shared helpers of the household tests."""

from __future__ import annotations

import pytest

from lovmm.task_table import TASK_TABLE, OvmmTaskSpec


def available_specs() -> list[OvmmTaskSpec]:
    """OVMM tasks whose tabletop task is registered (the second sim batch adds the rest)."""
    from lovmm.registry import TASKS

    return [s for s in TASK_TABLE if s.tabletop in TASKS]


def spec_params() -> list:
    """Every OVMM task as a pytest param, skipped when its tabletop task is not registered yet."""
    from lovmm.registry import TASKS

    out = []
    for s in TASK_TABLE:
        marks = [] if s.tabletop in TASKS else [pytest.mark.skip(reason=f"tabletop task '{s.tabletop}' not registered")]
        out.append(pytest.param(s, id=f"{s.letter}-{s.name}", marks=marks))
    return out
