"""The end-to-end OVMM agent: parse, localise, navigate, observe, act, repeat.

``OvmmAgent`` runs one instruction in a reset ``OvmmEnv``:

1. the instruction parser (``rules`` by default) gives ordered subtasks (workspace phrase,
   manipulation phrase);
2. the scene's vision-language map (built from RGB-D frames in the current scene, ``semantic``
   embedder by default) is queried with each workspace phrase, giving a region and a standing
   pose (paper §3.2); ``nav="gt"`` uses the scene's ground-truth standing poses instead (the
   oracle demonstrations and the fixed-route baseline);
3. the base plans on the map's obstacle grid and drives there (collisions checked against the
   simulator's ground truth);
4. at the workspace the robot observes top-down and acts: ``model.act(pick_obs, place_obs,
   manipulation)`` with a checkpoint, the simulator's oracle without one; for a cross-workspace
   task it picks, carries the object to the place workspace, observes there and places;
5. it repeats until the task is done or the step budget is spent.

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
    n_steps: int = 0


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
        embedder: str | dict = "semantic",
        cell_size: float = 0.05,
        log: Callable[[str], None] | None = None,
    ) -> None:
        if nav not in NAV_MODES:
            raise RunError(f"unknown navigation mode '{nav}'; choose one of {', '.join(NAV_MODES)}")
        self.model = model
        self.parser_spec = parser
        self.nav = nav
        self.embedder = embedder
        self.cell_size = float(cell_size)
        self.log = log or (lambda msg: None)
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
        names = list(env.layout.workspaces)
        for sub in subtasks:
            if sub.workspace not in env.layout.workspaces:
                raise RunError(
                    f"the instruction names the workspace '{sub.workspace}', which scene '{env.layout.name}' "
                    f"does not have; its workspaces: {', '.join(names)}"
                )
        from lovmm.sim.tasks.base import TaskResetError

        episode = AgentEpisode(instruction, subtasks, env.tsr)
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
        if self.model is None:
            self.log("no --checkpoint given: using the simulator's oracle for manipulation, so the pipeline can be seen working")
        while not env.done and episode.n_steps < budget:
            if not self._go(env, pick_sub.workspace, episode):
                break
            pick_obs = env.observe()
            lang = pick_sub.manipulation
            try:
                pick_pose, place_pose = self._choose(env, pick_obs, None, lang)
            except TaskResetError as exc:  # the oracle sees nothing left to move
                episode.failures.append(str(exc))
                break
            if place_sub is None:
                res = env.step(pick_pose, place_pose)
                episode.frames.append(StepFrame(pick_obs, pick_obs, pick_pose, place_pose, res.ok, res.reason, lang))
            else:
                res = env.pick(pick_pose)
                if res.ok:
                    if not self._go(env, place_sub.workspace, episode):
                        env.place(place_pose)  # drop it where the robot stopped
                        break
                    place_obs = env.observe()
                    if self.model is not None:  # the place is found on the place workspace's image
                        place_pose = self._choose(env, pick_obs, place_obs, place_sub.manipulation)[1]
                    res = env.place(place_pose)
                else:
                    place_obs = pick_obs
                episode.frames.append(StepFrame(pick_obs, place_obs, pick_pose, place_pose, res.ok, res.reason, lang))
            episode.n_steps += 1
            if not res.ok:
                episode.failures.append(res.reason)
            self.log(f"step {episode.n_steps}: {'ok' if res.ok else 'failed'} ({res.reason}); TSR {env.tsr:.3f}")
        episode.tsr = env.tsr
        episode.path = np.array(env.driven)
        return episode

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

    def _go(self, env: Any, phrase: str, episode: AgentEpisode) -> bool:
        """Localise ``phrase`` and drive there; whether the robot now observes that workspace."""
        if self.nav == "gt":
            goal, grid = env.standing_pose(phrase), None
        else:
            from lovmm.mapping.query import QueryError, localize

            if phrase not in episode.queries:
                try:
                    episode.queries[phrase] = localize(episode.grid, phrase, start_xy=env.base[:2])
                except QueryError as exc:
                    episode.failures.append(f"localisation of '{phrase}' failed: {exc}")
                    episode.localized[phrase] = False
                    self.log(f"  could not localise '{phrase}': {exc}")
                    return False
            goal, grid = episode.queries[phrase].standing_xy_yaw, self._planning_grid(episode, env)
        nav = env.navigate(goal, grid=grid)
        ws = env.observed_workspace()
        seen = ws is not None and ws.name == phrase
        episode.localized[phrase] = episode.localized.get(phrase, True) and seen
        self.log(
            f"  navigated to '{phrase}' at ({goal[0]:.2f}, {goal[1]:.2f}, yaw {np.degrees(goal[2]):.0f} deg): "
            f"{nav.reason}, {nav.length:.2f} m; observes {ws.name if ws else 'nothing'!r}"
        )
        if not nav.ok or not seen:
            episode.failures.append(f"navigation to '{phrase}': {nav.reason}; observes {ws.name if ws else 'nothing'}")
        return seen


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
