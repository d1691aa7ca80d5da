"""``StepResult``: the outcome of a step of either environment, and which half of it failed."""

from __future__ import annotations

from dataclasses import dataclass


def pick_place_outcome(ok: bool, reason: str) -> tuple[bool, bool | None]:
    """(pick succeeded, place succeeded or None when not tried) of a one-call pick-and-place.

    A step that succeeded did both; one whose reason names the place picked and failed to place;
    any other failure is the pick's (the place was not tried).
    """
    if ok:
        return True, True
    return (True, False) if str(reason or "").strip().lower().startswith("place") else (False, None)


@dataclass
class StepResult:
    """Outcome of a step of either env: ``TabletopEnv.step``, ``OvmmEnv.step``/``pick``/``place``.

    ``pick_ok`` and ``place_ok`` say which half of a one-call pick-and-place (``step``) failed
    (``place_ok`` None: the place was not tried); ``pick`` and ``place`` leave them None.
    """

    ok: bool
    reason: str
    tsr: float
    done: bool
    pick_ok: bool | None = None
    place_ok: bool | None = None

    @classmethod
    def of_step(cls, ok: bool, reason: str, tsr: float, done: bool) -> StepResult:
        """The result of a one-call pick-and-place, with ``pick_ok`` and ``place_ok`` from its outcome."""
        pick_ok, place_ok = pick_place_outcome(ok, reason)
        return cls(ok, reason, tsr, done, pick_ok, place_ok)
