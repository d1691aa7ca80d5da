"""What the agent may use of a household episode, and what only the evaluator knows.

An ``OvmmEnv`` holds everything: the simulator, the scene's floor plan and workspace rectangles,
the task's spec and goals, its TSR and its oracle. An agent running a learned model must decide
on what a robot has, so ``OvmmAgent`` never holds the env itself. It holds a
``RobotInterface``:

- its own observation (``observe()``: the calibrated view, or the labelled ``workspace-gt``
  oracle frame when the env was made with it) and its own base pose (``base``: odometry) and
  driven path (``driven``);
- ``navigate(goal, grid)``: drive to a pose on a planning grid (the drive's own outcome: it
  ended at the goal, or where and on what it stopped: the bump sensor);
- ``pick``, ``place``, ``step``: the arm's primitives, whose outcome is the gripper's own
  (the suction held something; the motion ran), never the task's success;
- ``instruction``: the instruction the environment issues now, per step (CLIPort's
  convention: a task with a new instruction per step issues it after each step);
- ``done``, ``max_steps``, ``n_steps``: the episode's end and step budget (the benchmark's,
  labelled "episode end: benchmark" in every record);
- ``scene``: which home the robot is in (which map to use) and ``build_map``: the robot's
  mapping tour of it before the episode.

Anything else (``tsr``, ``spec``, ``layout``, ``observed_workspace``, ``standing_pose``, the
occupancy ground truth, the oracle) raises ``GroundTruthAccess``, unless the interface was made
with ``oracle_hands=True`` (the oracle's manipulation: ``oracle_act``, ``oracle_place``,
``oracle_extra``) or ``annotated_routes=True`` (the FNR baseline's fixed routes:
``route_pose``). Those runs are labelled oracle.

``GroundTruthObserver`` is the evaluator's side: it reads the env's ground truth to record, beside
what the agent did, whether a parse named the task's workspaces, whether a goal's view held the
true workspace and what the robot then observed. Its methods write into the episode record and
return nothing the agent decides on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np


class GroundTruthAccess(RuntimeError):
    """The agent reached for something a robot does not have (the evaluator's ground truth).

    Not an ``AttributeError``: ``getattr(robot, name, default)`` raises too, so a probe cannot
    quietly fall back to ground truth elsewhere.
    """


@dataclass(frozen=True)
class ActionOutcome:
    """A primitive's outcome as the robot knows it: it ran (``ok``), why not, and whether the episode ended."""

    ok: bool
    reason: str
    done: bool
    pick_ok: bool | None = None  # a one-call pick-and-place (``step``): the pick succeeded
    place_ok: bool | None = None  # ... and the place (None: not tried)


_ALLOWED = ("observe", "base", "driven", "navigate", "pick", "place", "step", "instruction", "done", "max_steps",
            "n_steps", "holding", "scene", "view", "build_map")


class RobotInterface:
    """The agent-facing side of an ``OvmmEnv`` (see the module docstring); anything else raises."""

    __slots__ = ("_annotated_routes", "_env", "_oracle_hands")

    def __init__(self, env: Any, oracle_hands: bool = False, annotated_routes: bool = False) -> None:
        object.__setattr__(self, "_env", env)
        object.__setattr__(self, "_oracle_hands", bool(oracle_hands))
        object.__setattr__(self, "_annotated_routes", bool(annotated_routes))

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") and name.endswith("__"):  # Python's own protocol lookups
            raise AttributeError(name)
        raise GroundTruthAccess(
            f"the agent asked for '{name}', which a robot does not have (the evaluator's ground truth); "
            f"the agent may use {', '.join(_ALLOWED)}"
            + (", route_pose" if self._annotated_routes else "")
            + (", oracle_act, oracle_place, oracle_extra" if self._oracle_hands else "")
        )

    def __setattr__(self, name: str, value: Any) -> None:
        raise GroundTruthAccess(f"the agent may not set '{name}' on the environment")

    # -- sensing ----------------------------------------------------------------------------
    def observe(self) -> Any:
        """The observation the robot takes now (``view`` says which frame)."""
        return self._env.observe()

    @property
    def view(self) -> str:
        """The observation frame: ``robot`` (its own view) or ``workspace-gt`` (an oracle frame, labelled)."""
        return str(getattr(self._env, "view", "workspace-gt"))

    @property
    def base(self) -> np.ndarray:
        """(x, y, yaw) of the base: odometry."""
        return np.array(self._env.base, dtype=np.float64)

    @property
    def driven(self) -> list[np.ndarray]:
        """The xy poses the base went through (odometry's track)."""
        return [np.array(p, dtype=np.float64) for p in self._env.driven]

    @property
    def holding(self) -> bool:
        """Whether the suction holds something (the gripper's own sensor)."""
        return self._env.held is not None

    @property
    def scene(self) -> str:
        """The home the robot is in: which map to use."""
        return str(self._env.layout.name)

    def build_map(self, cell_size: float, embedder: Any) -> Any:
        """The robot's mapping tour of its home before the episode: RGB-D frames from the map
        builder's camera poses on the free floor, embedded with ``embedder`` (the robot is out of
        the frames while they are taken)."""
        from lovmm.mapping.builder import build_map

        env = self._env
        with env.robot_hidden():
            return build_map(env.layout, cell_size=cell_size, embedder=embedder, scene_name=env.layout.name)

    # -- language and the episode ---------------------------------------------------------
    @property
    def instruction(self) -> str:
        """The instruction the environment issues for the current step."""
        return str(self._env.instruction)

    @property
    def done(self) -> bool:
        """The episode's end (the benchmark's: its goals met or its budget spent)."""
        return bool(self._env.done)

    @property
    def max_steps(self) -> int:
        """The episode's step budget (the benchmark's)."""
        return int(self._env.max_steps)

    @property
    def n_steps(self) -> int:
        """Steps of the budget used so far."""
        return int(self._env.n_steps)

    # -- acting ---------------------------------------------------------------------------
    def navigate(self, goal: Any, grid: Any) -> Any:
        """Plan on ``grid`` (the agent's own map) and drive to ``goal`` (x, y, yaw).

        Only the FNR baseline (``annotated_routes``) may leave ``grid`` out: its fixed routes are
        planned on the scene's ground-truth occupancy (oracle navigation, labelled so)."""
        if grid is None and not self._annotated_routes:
            raise GroundTruthAccess("navigate needs the agent's own planning grid (the env's default is its ground truth)")
        from lovmm.nav.controller import plan_and_drive

        return plan_and_drive(self._env, goal, grid=grid)

    def pick(self, pick_pose: Any) -> ActionOutcome:
        return _outcome(self._env.pick(pick_pose))

    def place(self, place_pose: Any) -> ActionOutcome:
        return _outcome(self._env.place(place_pose))

    def step(self, pick_pose: Any, place_pose: Any, counted: bool = True) -> ActionOutcome:
        """Pick and place on the one view in front of the robot; ``counted=False`` keeps the budget
        (the extra step belongs to the step before it)."""
        return _outcome(self._env.step(pick_pose, place_pose, counted=counted))

    # -- labelled oracle options -----------------------------------------------------------
    def route_pose(self, index: int) -> np.ndarray:
        """The annotated standing pose of the task's ``index``-th workspace (0: the pick one, -1: the
        place one): the FNR baseline's fixed route (oracle navigation)."""
        if not self._annotated_routes:
            return self.__getattr__("route_pose")
        return self._env.standing_pose(self._env.spec.workspaces[index])

    def oracle_act(self) -> tuple[np.ndarray, np.ndarray]:
        self._require_oracle("oracle_act")
        return self._env.oracle_act()

    def oracle_place(self) -> np.ndarray:
        self._require_oracle("oracle_place")
        return self._env.oracle_place()

    def oracle_extra(self) -> tuple[np.ndarray, np.ndarray]:
        self._require_oracle("oracle_extra")
        return self._env.oracle_extra()

    def _require_oracle(self, name: str) -> None:
        if not self._oracle_hands:
            self.__getattr__(name)


def _outcome(res: Any) -> ActionOutcome:
    return ActionOutcome(bool(res.ok), str(res.reason or ""), bool(res.done), getattr(res, "pick_ok", None),
                         getattr(res, "place_ok", None))


class GroundTruthObserver:
    """The evaluator's record of an agent's episode: what the env's ground truth says about it.

    Nothing here is returned to the agent's decisions: ``after_drive`` and ``after_parse`` write
    into the record they are given.
    """

    def __init__(self, env: Any) -> None:
        self._env = env

    def workspaces(self) -> list[str]:
        """The task's workspaces in order (pick, then place)."""
        spec = getattr(self._env, "spec", None)
        return list(getattr(spec, "workspaces", ()) or ())

    def truth(self, role_index: int) -> str | None:
        """The scene workspace of a subtask by position (0: the pick one, -1: the place one)."""
        names = self.workspaces()
        return names[role_index] if names else None

    def parse_ok(self, subtasks: list[Any]) -> bool:
        """The parse gave one subtask per workspace of the task."""
        names = self.workspaces()
        return bool(names) and len(subtasks) == len(names)

    def after_drive(self, entry: dict[str, Any], goal: Any, truth: str | None) -> None:
        """Record whether ``goal``'s view held ``truth`` (no goal: it did not) and what the robot observes now."""
        entry["truth"] = truth
        entry["localised"] = None if truth is None else goal is not None and _view_holds(self._env, goal, truth)
        ws = self._env.observed_workspace()
        entry["observes"] = ws.name if ws is not None else None
        entry["observes_truth"] = None if truth is None else (ws is not None and ws.name == truth)

    @property
    def tsr(self) -> float:
        return float(self._env.tsr)

    def lifted(self) -> str | None:
        """The object the step just taken lifted (its name; None: nothing), for the step's record."""
        return self._env.lifted_object


class NoObserver:
    """The observer of an agent handed a bare ``RobotInterface``: no ground truth to record."""

    def truth(self, role_index: int) -> None:
        return None

    def parse_ok(self, subtasks: list[Any]) -> bool:
        return True

    def after_drive(self, entry: dict[str, Any], goal: Any, truth: str | None) -> None:
        entry.update(truth=None, localised=None, observes=None, observes_truth=None)

    @property
    def tsr(self) -> float | None:
        return None

    def lifted(self) -> str | None:
        return None


def _view_holds(env: Any, goal: Any, truth: str) -> bool:
    """Whether a robot standing at ``goal`` would observe the workspace ``truth`` (the scene's ground truth)."""
    try:
        ws = env.layout.observed_workspace(np.asarray(goal, dtype=np.float64))
    except Exception:  # noqa: BLE001 - a pose off the scene observes nothing
        return False
    return ws is not None and ws.name == truth
