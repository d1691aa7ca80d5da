"""The end-to-end OVMM agent: parse, localise, navigate, observe, act, repeat.

``OvmmAgent`` runs one instruction in a reset ``OvmmEnv``:

1. the instruction parser (``rules`` by default) gives ordered subtasks (workspace phrase,
   manipulation phrase);
2. the scene's vision-language map (built from RGB-D frames in the current scene; the learned
   ``lseg-tiny`` embedder by default, ``semantic`` is the ground-truth oracle) is queried with
   each workspace phrase, whatever the parser gave ("the couch", "the rug in the living room"),
   giving a region and a standing pose (paper §3.2, ``lovmm.mapping.query``); ``nav="gt"``
   uses the scene's ground-truth standing poses instead (the oracle demonstrations and the
   fixed-route baseline);
3. the base plans on the map's obstacle grid and drives there (collisions checked against the
   simulator's ground truth);
4. at the workspace the robot observes top-down and acts: ``model.act(pick_obs, place_obs,
   manipulation)`` with a checkpoint, the simulator's oracle without one; for a cross-workspace
   task it picks, carries the object to the place workspace, observes there and places;
5. for a cross-workspace task, after each place the robot takes the paper's *additional
   pick-and-place step* (appendix: "we add an additional pick-and-place action step after the
   robot places the object from the previous workspace for more robust manipulation"): still at
   the place workspace it observes again and runs one pick-and-place on that one image
   (``model.act(obs, None, manipulation)``, as for a single-workspace task), so an object that
   landed off its target can be put right. It belongs to the step it follows (it does not use up
   the task's step budget), is skipped once the task is done, and is recorded as a frame of
   kind ``extra`` (``extra_step=False`` leaves it out). The oracle takes it only where the env's
   ``oracle_act`` has a move on the place workspace (otherwise it is recorded as skipped);
6. it repeats until the task is done or the step budget is spent.

What happened is recorded for the phase breakdown (``lovmm.eval.phases``): whether the parse
gave one subtask per workspace of the task, per navigation the goal, whether the goal's view
holds the subtask's true workspace (localisation, checked on the scene's ground truth), whether
the drive arrived and what the robot then observed; per step its kind (``pick-place``, ``cross``
or ``extra``) and whether its pick and its place succeeded.

``task_for_instruction`` picks the OVMM task of a scene that a parsed instruction names.
``lovmm run`` (``lovmm.run``) drives the agent from the command line and draws its pictures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from lovmm import geometry
from lovmm.data.episode import Observation

NAV_MODES = ("map", "gt")
KEEP_OUT = 0.32  # metres around a floor-level workspace region the base's centre stays out of


class RunError(ValueError):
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


def _keep_out_map_class() -> type:
    from lovmm.mapping.grid import GridMap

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
        if nav not in NAV_MODES:
            raise RunError(f"unknown navigation mode '{nav}'; choose one of {', '.join(NAV_MODES)}")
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
        """The vision-language map of the env's current scene (robot moved out of view while it is built)."""
        from lovmm.mapping.builder import build_map
        from lovmm.sim import poses

        hidden = poses.make_pose([env.base[0], env.base[1], -20.0])
        env.robot.move_base(hidden)
        try:
            return build_map(env.layout, cell_size=self.cell_size, embedder=self.embedder, scene_name=env.layout.name)
        finally:
            env._set_base(env.base)

    def _act(self, pick_obs: Observation, place_obs: Observation | None, lang: str) -> dict[str, Any]:
        import torch

        with torch.no_grad():
            return dict(self.model.act(pick_obs, place_obs, lang))

    # -- the loop -------------------------------------------------------------------------
    def run(self, env: Any, instruction: str | None = None, max_steps: int | None = None,
            grid: Any = None, subtasks: list[Any] | None = None) -> AgentEpisode:
        """Execute ``instruction`` (default: the env's own) in the reset ``env``.

        ``grid`` is a map of the scene built earlier (``lovmm map build``, or ``build_map``);
        without one the map is built now from the scene as it is (task objects included).
        ``subtasks``: the instruction's parse when the caller has it already (not parsed again).
        """
        instruction = instruction if instruction is not None else env.instruction
        subtasks = list(subtasks) if subtasks is not None else self.parse(instruction)
        # whatever workspace phrases the parser gave are localised on the map (no exact-name check)
        from lovmm.sim.tasks.base import TaskResetError

        episode = AgentEpisode(instruction, subtasks, env.tsr)
        truths = _true_workspaces(env, subtasks)
        episode.parse_ok = truths is not None
        truths = truths or [None] * len(subtasks)
        for i, sub in enumerate(subtasks, 1):
            self.log(f"subtask {i}/{len(subtasks)}: go to the '{sub.workspace}', then '{sub.manipulation}' ({sub.role})")
        if self.nav == "map" and grid is not None:
            scene = grid.meta.get("scene")
            if scene and scene != env.layout.name:
                raise RunError(f"the map is of scene '{scene}', not '{env.layout.name}'; build one with "
                               f"`lovmm map build --scene {env.layout.name}`")
            episode.grid = grid
        elif self.nav == "map":
            self.log(f"building the map of '{env.layout.name}' ({self.embedder if isinstance(self.embedder, str) else 'custom'} embedder)...")
            episode.grid = self.build_map(env)
        budget = env.max_steps if max_steps is None else min(max_steps, env.max_steps)
        pick_sub, place_sub = subtasks[0], (subtasks[-1] if len(subtasks) > 1 else None)
        pick_truth, place_truth = truths[0], truths[-1]
        if self.model is None:
            self.log("no --checkpoint given: using the simulator's oracle for manipulation, so the pipeline can be seen working")
        while not env.done and episode.n_steps < budget:
            if not self._go(env, pick_sub.workspace, episode, truth=pick_truth):
                break
            pick_obs = env.observe()
            lang = pick_sub.manipulation
            try:
                pick_pose, place_pose = self._choose(env, pick_obs, None, lang)
            except TaskResetError as exc:  # the oracle sees nothing left to move
                episode.failures.append(str(exc))
                break
            arrived = True
            if place_sub is None:
                res = env.step(pick_pose, place_pose)
                pick_ok, place_ok = _step_outcome(res)
                episode.frames.append(StepFrame(pick_obs, pick_obs, pick_pose, place_pose, res.ok, res.reason, lang,
                                                "pick-place", pick_ok, place_ok))
            else:
                res = env.pick(pick_pose)
                place_obs, place_ok = pick_obs, None
                if res.ok:
                    arrived = self._go(env, place_sub.workspace, episode, truth=place_truth)
                    if not arrived:
                        dropped = env.place(place_pose)  # drop it where the robot stopped
                        res = type(dropped)(False, f"navigation to the place workspace failed; {dropped.reason}",
                                            dropped.tsr, dropped.done)
                    else:
                        place_obs = env.observe()
                        if self.model is not None:  # the place is found on the place workspace's image
                            place_pose = self._choose(env, pick_obs, place_obs, place_sub.manipulation)[1]
                        else:  # the oracle's place, in the frame of the view the robot has now
                            place_pose = env.oracle_place()
                        res = env.place(place_pose)
                    place_ok = bool(res.ok) if arrived else False
                episode.frames.append(StepFrame(pick_obs, place_obs, pick_pose, place_pose, res.ok, res.reason, lang,
                                                "cross", place_ok is not None, place_ok))
            episode.n_steps += 1
            if not res.ok:
                episode.failures.append(res.reason)
            self.log(f"step {episode.n_steps}: {'ok' if res.ok else 'failed'} ({res.reason}); TSR {env.tsr:.3f}")
            if not arrived:
                break
            if place_sub is not None and place_ok is not None and self.extra_step:
                self._extra_step(env, place_sub.manipulation, episode)
        episode.tsr = env.tsr
        episode.path = np.array(env.driven)
        return episode

    def _extra_step(self, env: Any, lang: str, episode: AgentEpisode) -> None:
        """The paper's additional pick-and-place step at the place workspace (see the module docstring).

        The robot stands where it placed; it observes again and picks and places on that one
        image. The step is not counted against the task's budget: ``env.n_steps`` is the same
        after it as before (an env whose ``step`` takes ``counted=False`` is asked so).
        """
        from lovmm.sim.tasks.base import TaskResetError

        entry: dict[str, Any] = {"after_step": episode.n_steps, "taken": False, "reason": "", "ok": None,
                                 "tsr_before": float(env.tsr), "tsr_after": float(env.tsr)}
        episode.extra.append(entry)
        if env.tsr >= 1.0 - 1e-6:
            entry["reason"] = "the task is done"
            return
        obs = env.observe()
        if self.model is None:
            try:
                pick_pose, place_pose = env.oracle_act()
            except (TaskResetError, ValueError) as exc:  # ValueError: OvmmError (the oracle acts on the pick workspace)
                entry["reason"] = f"the oracle has no move on the place workspace ({_first_line(exc)})"
                self.log(f"  extra step skipped: {entry['reason']}")
                return
        else:
            out = self._act(obs, None, lang)
            pick_pose = np.asarray(out["pick_pose"], dtype=np.float64)
            place_pose = np.asarray(out["place_pose"], dtype=np.float64)
        res = _uncounted_step(env, pick_pose, place_pose)
        pick_ok, place_ok = _step_outcome(res)
        entry.update(taken=True, ok=bool(res.ok), reason=str(res.reason or ""), tsr_after=float(env.tsr))
        episode.frames.append(StepFrame(obs, obs, pick_pose, place_pose, res.ok, res.reason, lang, "extra",
                                        pick_ok, place_ok))
        self.log(f"  extra pick-and-place at the place workspace: {'ok' if res.ok else 'failed'} ({res.reason}); "
                 f"TSR {env.tsr:.3f}")

    def _choose(self, env: Any, pick_obs: Observation, place_obs: Observation | None, lang: str) -> tuple[np.ndarray, np.ndarray]:
        if self.model is None:
            return env.oracle_act()
        out = self._act(pick_obs, place_obs, lang)
        return np.asarray(out["pick_pose"], dtype=np.float64), np.asarray(out["place_pose"], dtype=np.float64)

    def _planning_grid(self, episode: AgentEpisode, env: Any) -> Any:
        """The map whose planning grid also keeps the base's centre off every floor-level workspace.

        Furniture workspaces are obstacles already; a carpet or a floor patch is walkable, and a
        map may not show the objects lying on it (built before they were put down, or too flat to
        count as obstacles), so the planner would route the robot over them. The agent knows the
        observed region's size (``geometry.WORKSPACE_SIZE``): it keeps out of that rectangle,
        grown by ``KEEP_OUT`` and laid along the patch's major axis at its centre.
        """
        from lovmm.mapping.query import QueryError, localize

        grid = episode.grid
        if episode.keep_out is None:
            keep = np.zeros(grid.shape, dtype=bool)
            rows, cols = np.indices(grid.shape)
            cells = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1))
            half = np.array(geometry.WORKSPACE_SIZE) / 2 + KEEP_OUT
            for name in grid.meta.get("workspace_names") or list(env.layout.workspaces):
                try:
                    mask = localize(grid, name).mask
                except QueryError:
                    continue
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

    def _go(self, env: Any, phrase: str, episode: AgentEpisode, truth: str | None = None) -> bool:
        """Localise ``phrase`` and drive there; whether the robot now observes that workspace.

        ``truth`` is the scene's name of the workspace the subtask means (the task's); with
        ``nav="gt"`` its ground-truth standing pose is the goal. Each call appends to
        ``episode.navigation`` ``{"workspace": phrase, "truth", "goal": [x, y, yaw] or None,
        "localised": the goal's view holds ``truth`` (ground truth of the scene; None without a
        truth), "arrived": the drive reached the goal, "observes": the workspace the robot then
        observes, "reason"}``.
        """
        entry: dict[str, Any] = {"workspace": phrase, "truth": truth, "goal": None, "localised": False,
                                 "arrived": False, "observes": None, "reason": ""}
        episode.navigation.append(entry)
        if self.nav == "gt":
            goal, grid = env.standing_pose(truth or phrase), None
        else:
            from lovmm.mapping.query import QueryError, localize

            if phrase not in episode.queries:
                try:
                    # the other workspaces' regions: an object the map has no region of is not on them
                    others = [q.mask for p, q in episode.queries.items() if p != phrase]
                    episode.queries[phrase] = localize(episode.grid, phrase, start_xy=env.base[:2], exclude=others)
                except QueryError as exc:
                    episode.failures.append(f"localisation of '{phrase}' failed: {exc}")
                    episode.localized[phrase] = False
                    entry["reason"] = f"localisation failed: {_first_line(exc)}"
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
            goal, grid = query.standing_xy_yaw, self._planning_grid(episode, env)
            for key in ("support_of", "anchor_not_found", "relation_relaxed"):
                if getattr(query, key):
                    entry[key] = getattr(query, key)
        entry["goal"] = [round(float(v), 4) for v in np.asarray(goal)[:3]]
        entry["localised"] = None if truth is None else _view_holds(env, goal, truth)
        nav = env.navigate(goal, grid=grid)
        ws = env.observed_workspace()
        entry.update(arrived=bool(nav.ok), observes=ws.name if ws is not None else None, reason=str(nav.reason))
        seen = ws is not None and ws.name == (truth or phrase)
        episode.localized[phrase] = episode.localized.get(phrase, True) and seen
        self.log(
            f"  navigated to '{phrase}' at ({goal[0]:.2f}, {goal[1]:.2f}, yaw {np.degrees(goal[2]):.0f} deg): "
            f"{nav.reason}, {nav.length:.2f} m; observes {ws.name if ws else 'nothing'!r}"
        )
        if not nav.ok or not seen:
            episode.failures.append(f"navigation to '{phrase}': {nav.reason}; observes {ws.name if ws else 'nothing'}")
        return seen


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _true_workspaces(env: Any, subtasks: list[Any]) -> list[str] | None:
    """The scene's workspace each subtask means (the task's, in order), or None when the parse does
    not give one subtask per workspace of the task (a failed parse)."""
    spec = getattr(env, "spec", None)
    names = list(getattr(spec, "workspaces", ()) or ())
    if not names or len(subtasks) != len(names):
        return None
    return names


def _view_holds(env: Any, goal: Any, truth: str) -> bool:
    """Whether a robot standing at ``goal`` would observe the workspace ``truth`` (the scene's ground truth)."""
    try:
        ws = env.layout.observed_workspace(np.asarray(goal, dtype=np.float64))
    except Exception:  # noqa: BLE001 - a pose off the scene observes nothing
        return False
    return ws is not None and ws.name == truth


def _step_outcome(res: Any) -> tuple[bool, bool | None]:
    """(pick succeeded, place succeeded or None when not tried) of a one-call pick-and-place step
    (from its failure reason: ``lovmm.eval.phases.step_outcome``)."""
    from lovmm.eval.phases import step_outcome

    pick_ok, place_ok = step_outcome({"ok": bool(res.ok), "reason": str(res.reason or "")})
    return bool(pick_ok), place_ok


def _uncounted_step(env: Any, pick_pose: np.ndarray, place_pose: np.ndarray) -> Any:
    """``env.step`` without using up a step of the budget (the extra step belongs to the step before)."""
    import inspect

    if "counted" in inspect.signature(env.step).parameters:
        return env.step(pick_pose, place_pose, counted=False)
    n = env.n_steps
    env.n_steps = max(0, n - 1)  # the step before stands aside while this one runs ...
    try:
        return env.step(pick_pose, place_pose)
    finally:
        env.n_steps = n  # ... and the count is what it was


# -- choosing the task from an instruction ------------------------------------------------

# Words of a manipulation phrase that pick one OVMM task among those sharing a scene and workspaces.
_TASK_HINTS: dict[str, tuple[str, ...]] = {
    "A": ("block",), "B": (), "C": (), "D": ("hole",), "E": ("box",), "F": ("bowl",),
    "G": ("box", "tilted"), "H": ("bowl", "tilted"),
}


def task_for_instruction(scene: str, subtasks: list[Any]) -> str:
    """The OVMM task of ``scene`` whose workspaces (and objects) the parsed instruction names."""
    from lovmm.task_table import TASK_TABLE

    visited = tuple(dict.fromkeys(s.workspace for s in subtasks))
    in_scene = [s for s in TASK_TABLE if s.scene == scene]
    same = [s for s in in_scene if s.workspaces == visited]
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
