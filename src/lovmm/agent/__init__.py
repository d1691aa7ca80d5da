"""The end-to-end OVMM agent: parse, localise, navigate, observe, act, repeat.

``OvmmAgent`` runs one episode in a reset ``OvmmEnv``, deciding on what a robot has only: it
holds the env's ``RobotInterface`` (``lovmm.agent.interface``: its view, odometry, drive, arm,
the instruction issued now, the episode's end and budget); in a learned run anything else
raises ``GroundTruthAccess``. The evaluator's ``GroundTruthObserver`` records beside it what
the ground truth says and never changes what it does. Per step:

1. it reads the instruction the environment issues now (a new one after each step on some
   tasks: C, D, N, P) and parses it (``rules`` by default) into ordered subtasks (workspace
   phrase, manipulation phrase); the model hears that step's manipulation phrase, as the
   demonstrations record it;
2. the scene's vision-language map (the learned ``lseg-tiny`` embedder by default; ``semantic``
   is the ground-truth oracle) is queried with each workspace phrase, whatever the parser gave
   ("the couch", "the rug in the living room"), giving a region and a standing pose (paper
   §3.2, ``lovmm.mapping.query``); ``nav="gt"`` drives the annotated fixed routes instead (the
   FNR baseline and the oracle demonstrations with ground-truth navigation: labelled oracle);
3. the base plans on the map's obstacle grid, kept off the map's own walkable regions (rugs),
   and drives there; arrival is the drive's own outcome (it ended at the planned pose). Whether
   the view then held the true workspace is the evaluator's record (localise/navigate phases);
4. at the workspace the robot observes and acts: ``model.act(pick_obs, place_obs,
   manipulation)`` with a checkpoint, the simulator's oracle without one; for a cross-workspace
   task it picks, carries the object to the place workspace, observes there and places;
5. after each cross-workspace place the robot takes the paper's *additional pick-and-place
   step* (appendix: "we add an additional pick-and-place action step after the robot places the
   object from the previous workspace for more robust manipulation"): still at the place
   workspace it observes again and runs one pick-and-place on that one image
   (``model.act(obs, None, manipulation)``). It is the agent's own decision: always taken unless
   the episode has ended, never on the TSR. It belongs to the step it follows (it does not use up
   the budget) and is recorded as a frame of kind ``extra`` (``extra_step=False`` leaves it out).
   The oracle's extra step (``OvmmEnv.oracle_extra``) picks the object it just placed where it
   lies and places it at the pose it meant: the demonstrations hold the step too;
6. it repeats until the episode ends or the step budget is spent.

What happened is recorded for the phase breakdown (``lovmm.eval.phases``): whether each parse
gave one subtask per workspace of the task, per navigation the goal, the drive's outcome and the
evaluator's view of it; per step its kind (``pick-place``, ``cross`` or ``extra``) and whether its
pick and its place succeeded.

``task_for_instruction`` picks the OVMM task of a scene that a parsed instruction names.
``lovmm run`` (``lovmm.run``) drives the agent from the command line and draws its pictures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from lovmm import geometry
from lovmm.core.observation import Observation
from lovmm.errors import LovmmError
from lovmm.protocol import AGENT_NAV_MODES

KEEP_OUT = 0.32  # metres around a floor-level workspace region the base's centre stays out of


class RunError(LovmmError, ValueError):
    """Bad input to ``lovmm run`` or the agent (one line saying what was wrong and what would be right)."""


@dataclass
class StepFrame:
    """What the agent saw and chose at one manipulation step."""

    pick_obs: Observation
    place_obs: Observation
    pick_pose: np.ndarray
    place_pose: np.ndarray
    ok: bool
    reason: str
    lang: str
    kind: str = "pick-place"  # "pick-place" (one workspace), "cross" (pick, drive, place) or "extra" (the extra step)
    pick_ok: bool | None = None  # the pick succeeded (None: unknown)
    place_ok: bool | None = None  # the place succeeded (None: not tried)
    # the model's own pixels of its pick (on pick_obs) and place (on place_obs); None for the oracle,
    # which acts in poses (the pictures then draw a pose at its pixel)
    pick_px: tuple[int, int] | None = None
    place_px: tuple[int, int] | None = None
    # the evaluator's record beside the step (never read by the agent): the object its pick lifted
    lifted: str | None = None


@dataclass
class AgentEpisode:
    """The outcome of one instruction: subtasks, localisation, frames, path and TSR."""

    instruction: str
    subtasks: list[Any]
    tsr: float
    frames: list[StepFrame] = field(default_factory=list)
    localized: dict[str, bool] = field(default_factory=dict)  # workspace phrase -> its standing pose observes it
    queries: dict[str, Any] = field(default_factory=dict)  # workspace phrase -> QueryResult (nav="map")
    path: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    grid: Any = None  # the GridMap used (nav="map")
    keep_out: Any = None  # (rows, cols) bool: workspace regions the base does not cross
    failures: list[str] = field(default_factory=list)
    n_steps: int = 0  # steps of the task's budget (extra steps belong to the step they follow)
    parse_ok: bool = True  # one subtask per workspace of the task
    navigation: list[dict[str, Any]] = field(default_factory=list)  # one entry per drive (see ``OvmmAgent._go``)
    extra: list[dict[str, Any]] = field(default_factory=list)  # one entry per extra step, taken or skipped
    instructions: list[str] = field(default_factory=list)  # the instruction each step was taken on (per-step language)


def _keep_out_map_class() -> type:
    from lovmm.core.grid import GridMap

    @dataclass
    class KeepOutMap(GridMap):
        """A map whose planning grid also forbids ``keep_out`` cells to the robot's centre."""

        keep_out: np.ndarray | None = None

        def blocked(self, robot_radius: float = 0.0, unknown_is_blocked: bool = True) -> np.ndarray:
            base = super().blocked(robot_radius, unknown_is_blocked)
            return base if self.keep_out is None else base | self.keep_out

    return KeepOutMap


def _KeepOutMap(**kwargs: Any) -> Any:
    global _KEEP_OUT_CLS
    if _KEEP_OUT_CLS is None:
        _KEEP_OUT_CLS = _keep_out_map_class()
    return _KEEP_OUT_CLS(**kwargs)


_KEEP_OUT_CLS: type | None = None


class OvmmAgent:
    """Parse -> map -> navigate -> observe -> act, repeated (see the module docstring)."""

    def __init__(
        self,
        model: Any = None,
        parser: str | dict = "rules",
        nav: str = "map",
        embedder: str | dict | None = None,
        cell_size: float = 0.05,
        log: Callable[[str], None] | None = None,
        extra_step: bool = True,
    ) -> None:
        """``extra_step``: the paper's additional pick-and-place step after every cross-workspace place
        (on: the paper's protocol; see the module docstring)."""
        if nav not in AGENT_NAV_MODES:
            raise RunError(f"unknown navigation mode '{nav}'; choose one of {', '.join(AGENT_NAV_MODES)}")
        self.model = model
        self.parser_spec = parser
        self.nav = nav
        if embedder is None:  # the learned embedder with its shipped weights; "semantic" is the ground-truth oracle
            from lovmm.mapping.embedders import DEFAULT_EMBEDDER

            embedder = DEFAULT_EMBEDDER
        self.embedder = embedder
        self.cell_size = float(cell_size)
        self.log = log or (lambda msg: None)
        self.extra_step = bool(extra_step)
        self._parser = None

    # -- pieces ---------------------------------------------------------------------------
    def parse(self, instruction: str) -> list[Any]:
        """The ordered subtasks of an instruction (``InstructionError`` when it cannot be parsed)."""
        if self._parser is None:
            from lovmm.registry import PARSERS

            self._parser = PARSERS.build(self.parser_spec)
        return self._parser.parse(instruction)

    def build_map(self, env: Any) -> Any:
        """The vision-language map of the env's current scene (the robot's mapping tour; it is out of the frames)."""
        return _robot_side(env, oracle_hands=self.model is None)[0].build_map(self.cell_size, self.embedder)

    def _act(self, pick_obs: Observation, place_obs: Observation | None, lang: str,
             pick_px: tuple[int, int] | None = None, place: bool = True) -> dict[str, Any]:
        """The model's act. A model with ``act_in_parts`` (``LOVMMModule``) runs only the half asked
        for (``place=False``: the pick; ``pick_px``: the place at an earlier pick, the same numbers as
        one call); any other model runs whole (its place comes with its pick)."""
        import torch

        with torch.no_grad():
            if getattr(self.model, "act_in_parts", False) and (pick_px is not None or not place):
                return dict(self.model.act(pick_obs, place_obs, lang, pick_px=pick_px, place=place))
            return dict(self.model.act(pick_obs, place_obs, lang))

    # -- the loop -------------------------------------------------------------------------
    def run(self, env: Any, instruction: str | None = None, max_steps: int | None = None,
            grid: Any = None, subtasks: list[Any] | None = None) -> AgentEpisode:
        """Execute the episode in the reset ``env`` (an ``OvmmEnv``, or a bare ``RobotInterface``).

        The agent decides on the ``RobotInterface`` of the env only (``lovmm.agent.interface``): in a
        learned run anything else raises. An ``OvmmEnv`` also gives the evaluator's
        ``GroundTruthObserver``, which records beside each drive and parse what the ground truth
        says (localised, observes, parse ok) and never changes what the agent does.

        Language is per step: before each step the agent reads the instruction the environment
        issues now, parses it (when it changed) and hands the model that step's manipulation
        phrase, as the demonstrations record it. ``instruction``: the caller's words for the
        environment's first instruction (``lovmm run "..."``); they stand until the environment
        issues a new one. ``subtasks``: their parse, when the caller has it already.
        ``grid`` is a map of the scene built earlier (``lovmm map build``, or ``build_map``);
        without one the robot's mapping tour builds it now (task objects included).
        """
        from lovmm.lang.subtask import ParserError
        from lovmm.sim.tasks.base import TaskResetError

        robot, judge = _robot_side(env, oracle_hands=self.model is None, annotated_routes=self.nav == "gt")
        issued_first = robot.instruction
        given = instruction
        text = given if given is not None else issued_first
        subtasks = list(subtasks) if subtasks is not None else self.parse(text)
        episode = AgentEpisode(text, subtasks, judge.tsr)
        episode.parse_ok = judge.parse_ok(subtasks)
        for i, sub in enumerate(subtasks, 1):
            self.log(f"subtask {i}/{len(subtasks)}: go to the '{sub.workspace}', then '{sub.manipulation}' ({sub.role})")
        if self.nav == "map" and grid is not None:
            scene = grid.meta.get("scene")
            if scene and scene != robot.scene:
                raise RunError(f"the map is of scene '{scene}', not '{robot.scene}'; build one with "
                               f"`lovmm map build --scene {robot.scene}`")
            episode.grid = grid
        elif self.nav == "map":
            self.log(f"building the map of '{robot.scene}' ({self.embedder if isinstance(self.embedder, str) else 'custom'} embedder)...")
            episode.grid = robot.build_map(self.cell_size, self.embedder)
        budget = robot.max_steps if max_steps is None else min(max_steps, robot.max_steps)
        if self.model is None:
            self.log("no --checkpoint given: using the simulator's oracle for manipulation, so the pipeline can be seen working")
        parsed_text = text
        while not robot.done and episode.n_steps < budget:
            # the instruction of this step: the environment issues a new one per step on some tasks
            issued = robot.instruction
            step_text = given if given is not None and issued == issued_first else issued
            if step_text != parsed_text:
                try:
                    subtasks = self.parse(step_text)
                except ParserError as exc:
                    episode.failures.append(f"parse of step {episode.n_steps + 1}'s instruction failed: {_first_line(exc)}")
                    episode.parse_ok = False
                    break
                parsed_text = step_text
                episode.parse_ok = episode.parse_ok and judge.parse_ok(subtasks)
                self.log(f"step {episode.n_steps + 1}: the instruction is now '{step_text}'")
            episode.instructions.append(step_text)
            pick_sub, place_sub = subtasks[0], (subtasks[-1] if len(subtasks) > 1 else None)
            if not self._go(robot, pick_sub.workspace, episode, judge, 0):
                break
            pick_obs = robot.observe()
            lang = pick_sub.manipulation
            try:  # a cross-workspace step's place is chosen at the place workspace: the pick alone here
                pick_pose, place_pose, pick_px, place_px = self._choose(robot, pick_obs, None, lang,
                                                                        place=place_sub is None)
            except TaskResetError as exc:  # the oracle sees nothing left to move
                episode.failures.append(str(exc))
                break

            arrived = True
            if place_sub is None:
                res = robot.step(pick_pose, place_pose)
                pick_ok, place_ok = _step_outcome(res)
                episode.frames.append(StepFrame(pick_obs, pick_obs, pick_pose, place_pose, res.ok, res.reason, lang,
                                                "pick-place", pick_ok, place_ok, pick_px, place_px, judge.lifted()))
            else:
                res = robot.pick(pick_pose)
                lifted = judge.lifted()
                place_obs, place_ok, place_px = pick_obs, None, None
                if res.ok:
                    arrived = self._go(robot, place_sub.workspace, episode, judge, -1)
                    if not arrived:
                        place_pose = self._place_on_pick_image(robot, pick_obs, lang, pick_px, place_pose)
                        dropped = robot.place(place_pose)  # drop it where the robot stopped
                        res = type(dropped)(False, f"navigation to the place workspace failed; {dropped.reason}",
                                            dropped.done)
                    else:
                        place_obs = robot.observe()
                        if self.model is not None:  # the place is found on the place workspace's image
                            _, place_pose, _, place_px = self._choose(robot, pick_obs, place_obs, place_sub.manipulation,
                                                                      pick_px=pick_px)
                        else:  # the oracle's place, in the frame of the view the robot has now
                            place_pose = robot.oracle_place()
                        res = robot.place(place_pose)
                    place_ok = bool(res.ok) if arrived else False
                else:  # the record keeps the place the model would have made
                    place_pose = self._place_on_pick_image(robot, pick_obs, lang, pick_px, place_pose)
                episode.frames.append(StepFrame(pick_obs, place_obs, pick_pose, place_pose, res.ok, res.reason, lang,
                                                "cross", place_ok is not None, place_ok, pick_px, place_px, lifted))
            episode.n_steps += 1
            if not res.ok:
                episode.failures.append(res.reason)
            self.log(f"step {episode.n_steps}: {'ok' if res.ok else 'failed'} ({res.reason})"
                     + (f"; TSR {judge.tsr:.3f} (evaluator)" if judge.tsr is not None else ""))
            if not arrived:
                break
            if place_sub is not None and place_ok is not None and self.extra_step:
                self._extra_step(robot, lang, episode, judge)
        episode.tsr = judge.tsr
        episode.path = np.array(robot.driven)
        return episode

    def _extra_step(self, robot: Any, lang: str, episode: AgentEpisode, judge: Any) -> None:
        """The paper's additional pick-and-place step at the place workspace (see the module docstring).

        Taken after every cross-workspace place that went through, by the agent's own decision and
        never on the task's success: only the episode's end (the benchmark's) stops it. The robot
        stands where it placed; it observes again and picks and places on that one image, with the
        phrase of the step it follows. It does not use up a step of the budget.
        """
        from lovmm.sim.tasks.base import TaskResetError

        entry: dict[str, Any] = {"after_step": episode.n_steps, "taken": False, "reason": "", "ok": None,
                                 "tsr_before": judge.tsr, "tsr_after": judge.tsr}
        episode.extra.append(entry)
        if robot.done:
            entry["reason"] = "the episode is over"
            return
        obs = robot.observe()
        pick_px = place_px = None
        if self.model is None:
            try:
                pick_pose, place_pose = robot.oracle_extra()
            except (TaskResetError, ValueError) as exc:  # ValueError: OvmmError (no oracle place to follow)
                entry["reason"] = f"the oracle has no move on the place workspace ({_first_line(exc)})"
                self.log(f"  extra step skipped: {entry['reason']}")
                return
        else:
            pick_pose, place_pose, pick_px, place_px = self._choose(robot, obs, None, lang)
        res = robot.step(pick_pose, place_pose, counted=False)
        pick_ok, place_ok = _step_outcome(res)
        entry.update(taken=True, ok=bool(res.ok), reason=str(res.reason or ""), tsr_after=judge.tsr)
        episode.frames.append(StepFrame(obs, obs, pick_pose, place_pose, res.ok, res.reason, lang, "extra",
                                        pick_ok, place_ok, pick_px, place_px, judge.lifted()))
        self.log(f"  extra pick-and-place at the place workspace: {'ok' if res.ok else 'failed'} ({res.reason})")

    def _place_on_pick_image(self, robot: Any, pick_obs: Observation, lang: str, pick_px: tuple[int, int] | None,
                             place_pose: np.ndarray | None) -> np.ndarray:
        """``place_pose``, or (a model that acted in parts) its place on the pick image at its pick:
        needed only when a cross-workspace step does not reach the place workspace's image."""
        return place_pose if place_pose is not None else self._choose(robot, pick_obs, None, lang, pick_px=pick_px)[1]

    def _choose(self, robot: Any, pick_obs: Observation, place_obs: Observation | None, lang: str,
                pick_px: tuple[int, int] | None = None, place: bool = True,
                ) -> tuple[np.ndarray, np.ndarray | None, tuple[int, int] | None, tuple[int, int] | None]:
        """(pick pose, place pose, pick pixel, place pixel): the model's act (its own pixels), or the oracle's poses.

        ``place=False``: the place may be left out (None, for a model that acts in parts);
        ``pick_px``: the model's pick pixel on ``pick_obs`` from an earlier call (see ``_act``).
        """
        if self.model is None:
            pick_pose, place_pose = robot.oracle_act()
            return pick_pose, place_pose, None, None
        out = self._act(pick_obs, place_obs, lang, pick_px=pick_px, place=place)

        def px(key: str) -> tuple[int, int] | None:
            return None if out.get(key) is None else tuple(int(v) for v in np.asarray(out[key]).reshape(-1)[:2])

        def pose(key: str) -> np.ndarray | None:
            return None if out.get(key) is None else np.asarray(out[key], dtype=np.float64)

        return pose("pick_pose"), pose("place_pose"), px("pick_px"), px("place_px")

    def _planning_grid(self, episode: AgentEpisode) -> Any:
        """The map whose planning grid also keeps the base's centre off every floor-level region of the map.

        Furniture is an obstacle already; a rug is walkable, and a map may not show the objects
        lying on it (built before they were put down, or too flat to count as obstacles), so the
        planner would route the robot over them. The regions are the map's own: its cells labelled
        with a walkable category of the generic vocabulary (``map_floor_regions``), never the
        scene's workspace list. The agent knows the observed region's size
        (``geometry.WORKSPACE_SIZE``): it keeps out of that rectangle, grown by ``KEEP_OUT`` and
        laid along each region's major axis at its centre.
        """
        grid = episode.grid
        if episode.keep_out is None:
            keep = np.zeros(grid.shape, dtype=bool)
            rows, cols = np.indices(grid.shape)
            cells = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1))
            half = np.array(geometry.WORKSPACE_SIZE) / 2 + KEEP_OUT
            for mask in map_floor_regions(grid):
                if float(grid.obstacle[mask].mean()) >= 0.5:  # furniture: an obstacle already
                    continue
                rr, cc = np.nonzero(mask)
                pts = grid.cell_to_world(np.stack([rr, cc], axis=1))
                centre = pts.mean(axis=0)
                major = np.linalg.eigh(np.cov((pts - centre).T))[1][:, -1] if len(pts) >= 3 else np.array([1.0, 0.0])
                rel = cells - centre
                along, across = rel @ major, rel @ np.array([-major[1], major[0]])
                keep |= ((np.abs(along) <= half[0]) & (np.abs(across) <= half[1])).reshape(grid.shape)
            episode.keep_out = keep
        return _KeepOutMap(**{f.name: getattr(grid, f.name) for f in fields(grid)}, keep_out=episode.keep_out)

    def _go(self, robot: Any, phrase: str, episode: AgentEpisode, judge: Any, role_index: int) -> bool:
        """Localise ``phrase`` and drive there; whether the drive ended at the planned pose.

        Arrival is the agent's own: the drive's outcome. Each call appends to
        ``episode.navigation`` ``{"workspace": phrase, "goal": [x, y, yaw] or None, "arrived",
        "reason"}`` and what the evaluator's observer adds beside it (``truth``: the task's
        workspace the subtask means, ``localised``: the goal's view holds it, ``observes``: the
        workspace the robot then observes, ``observes_truth``), which the agent never reads.
        With ``nav="gt"`` the goal is the annotated route's standing pose of the task's
        ``role_index``-th workspace (the FNR baseline, oracle navigation).
        """
        truth = judge.truth(role_index) if episode.parse_ok else None
        entry: dict[str, Any] = {"workspace": phrase, "goal": None, "arrived": False, "reason": ""}
        episode.navigation.append(entry)
        if self.nav == "gt":
            goal, grid = robot.route_pose(role_index), None
        else:
            from lovmm.mapping.query import QueryError, localize

            if phrase not in episode.queries:
                try:
                    # the other workspaces' regions: an object the map has no region of is not on them
                    others = [q.mask for p, q in episode.queries.items() if p != phrase]
                    episode.queries[phrase] = localize(episode.grid, phrase, start_xy=robot.base[:2], exclude=others)
                except QueryError as exc:
                    episode.failures.append(f"localisation of '{phrase}' failed: {exc}")
                    episode.localized[phrase] = False
                    entry["reason"] = f"localisation failed: {_first_line(exc)}"
                    judge.after_drive(entry, None, truth)
                    self.log(f"  could not localise '{phrase}': {exc}")
                    return False
                query = episode.queries[phrase]
                if query.support_of:
                    self.log(f"  '{phrase}': the map has no region of the {query.support_of}; going to the surface "
                             "most likely holding it")
                if query.anchor_not_found:
                    self.log(f"  '{phrase}': the map has no region of the {query.anchor_not_found}; found the thing alone")
                if query.relation_relaxed:
                    self.log(f"  '{phrase}': nothing lies right next to the {query.anchor}; took the nearest one")
            query = episode.queries[phrase]
            goal, grid = query.standing_xy_yaw, self._planning_grid(episode)
            for key in ("support_of", "anchor_not_found", "relation_relaxed"):
                if getattr(query, key):
                    entry[key] = getattr(query, key)
        entry["goal"] = [round(float(v), 4) for v in np.asarray(goal)[:3]]
        nav = robot.navigate(goal, grid=grid)
        entry.update(arrived=bool(nav.ok), reason=str(nav.reason))
        judge.after_drive(entry, goal, truth)  # the evaluator's record; the agent does not read it
        if entry.get("observes_truth") is not None:
            episode.localized[phrase] = episode.localized.get(phrase, True) and bool(entry["observes_truth"])
        self.log(
            f"  navigated to '{phrase}' at ({goal[0]:.2f}, {goal[1]:.2f}, yaw {np.degrees(goal[2]):.0f} deg): "
            f"{nav.reason}, {nav.length:.2f} m"
            + (f"; (evaluator) observes {entry['observes']!r}" if entry.get("truth") else "")
        )
        if not nav.ok:
            episode.failures.append(f"navigation to '{phrase}': {nav.reason}")
        return bool(nav.ok)


def _robot_side(env: Any, oracle_hands: bool = False, annotated_routes: bool = False) -> tuple[Any, Any]:
    """The agent's ``RobotInterface`` of ``env`` and the evaluator's observer beside it.

    A bare ``RobotInterface`` comes with no observer (nothing of the ground truth is recorded).
    """
    from lovmm.agent.interface import GroundTruthObserver, NoObserver, RobotInterface

    if isinstance(env, RobotInterface):
        return env, NoObserver()
    return RobotInterface(env, oracle_hands=oracle_hands, annotated_routes=annotated_routes), GroundTruthObserver(env)


def map_floor_regions(grid: Any, min_cells: int = 4, merge_distance: float = 0.8,
                      temperature: float = 0.05) -> list[np.ndarray]:
    """(rows, cols) masks of the map's walkable regions (rugs, mats): the cells whose best label over the
    generic vocabulary (the map embedder's trained labels, as ``localize`` scores them) is a walkable
    category, parts closer than ``merge_distance`` taken as one, at least ``min_cells`` cells each."""
    from scipy import ndimage

    from lovmm.mapping.query import _Scorer, embedder_from_map
    from lovmm.mapping.vocabulary import load_vocabulary

    if not len(grid.observed):
        return []
    vocab = load_vocabulary()
    embedder = embedder_from_map(grid)
    trained = embedder.info().get("trained_labels")
    labels = [c for c in vocab.names if not trained or c in trained or c == vocab.other]
    walk = [labels.index(c) for c in vocab.of_kind("walkable") if c in labels]
    if not walk:
        return []
    label_map, _ = _Scorer(grid, embedder, temperature).label_map(labels)
    cells = np.isin(label_map, walk)
    r = max(0, round(merge_distance / 2 / grid.cell_size))
    grown = ndimage.binary_dilation(cells, structure=np.ones((2 * r + 1, 2 * r + 1), dtype=bool)) if r else cells
    parts, n = ndimage.label(grown, structure=np.ones((3, 3), dtype=bool))
    out = []
    for i in range(1, n + 1):
        mask = cells & (parts == i)
        if int(mask.sum()) >= min_cells:
            out.append(mask)
    return out


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _step_outcome(res: Any) -> tuple[bool, bool | None]:
    """(pick succeeded, place succeeded or None when not tried) of a one-call pick-and-place step
    (the step result's own ``pick_ok`` and ``place_ok``)."""
    return bool(res.pick_ok), res.place_ok


# -- choosing the task from an instruction ------------------------------------------------

# Words of a manipulation phrase that pick one OVMM task among those sharing a scene and workspaces.
_TASK_HINTS: dict[str, tuple[str, ...]] = {
    "A": ("block",), "B": (), "C": (), "D": ("hole",), "E": ("box",), "F": ("bowl",),
    "G": ("box", "tilted"), "H": ("bowl", "tilted"),
}


def task_for_instruction(scene: str, subtasks: list[Any]) -> str:
    """The OVMM task of ``scene`` whose workspaces (and objects) the parsed instruction names.

    This picks which benchmark episode ``lovmm run "..." --scene S`` sets up (the evaluator's side,
    before the agent runs): a parse's place phrases are as said ("the sofa", "the bed by the
    balcony"), so a task matches when each phrase may mean its workspace, in order
    (``lovmm.lang.places.could_name_all``).
    """
    from lovmm.lang.places import could_name_all
    from lovmm.task_table import TASK_TABLE

    visited = tuple(dict.fromkeys(s.workspace for s in subtasks))
    in_scene = [s for s in TASK_TABLE if s.scene == scene]
    same = [s for s in in_scene if could_name_all(visited, s.workspaces)]
    if not same:
        options = "; ".join(f"{s.name} ({' -> '.join(s.workspaces)})" for s in in_scene)
        raise RunError(
            f"no OVMM task of scene '{scene}' visits {' -> '.join(visited)}; its tasks: {options or 'none'} "
            "(name one with --task)"
        )
    text = subtasks[0].manipulation.lower()

    def score(spec) -> tuple[int, int]:
        hints = _TASK_HINTS.get(spec.letter, ())
        hits = sum(h in text for h in hints)
        sixdof = spec.name.endswith("-6dof")
        return (hits - (len(hints) - hits) if hints else 0, -int(sixdof))

    return max(same, key=score).name
