"""The agent acts on what a robot has: the strict ``RobotInterface``, per-step language, the extra step."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm.agent import OvmmAgent
from lovmm.agent.interface import ActionOutcome, GroundTruthAccess, RobotInterface
from lovmm.demos.household import household_episode
from lovmm.eval.ovmm import cached_scene_map
from lovmm.registry import TASKS
from lovmm.sim.household_env import OvmmEnv
from lovmm.task_table import TASK_TABLE

CENTRE = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0])
CROSS_TASK = "livingroom-carpet-bed-put-block-in-bowl"  # F


def _spec(letter: str):
    return next(s for s in TASK_TABLE if s.letter == letter)


class _CentreModel:
    """A learned-model stand-in that sees only what ``act`` is given (no env): the view's centre."""

    image_shape = (160, 320)

    def __init__(self) -> None:
        self.langs: list[str] = []

    def act(self, pick_obs, place_obs, lang):
        self.langs.append(lang)
        return {"pick_pose": CENTRE, "place_pose": CENTRE}


def test_the_interface_gives_what_a_robot_has_and_refuses_the_rest() -> None:
    with OvmmEnv(CROSS_TASK, "test", 0) as env:
        env.reset()
        robot = RobotInterface(env)
        assert robot.instruction == env.instruction
        assert np.allclose(robot.base, env.base) and robot.base is not env.base
        assert (robot.done, robot.max_steps, robot.n_steps, robot.holding) == (False, env.max_steps, 0, False)
        assert robot.observe().height.shape == env.observe().height.shape
        for name in ("tsr", "spec", "layout", "task", "world", "grid", "observed_workspace", "standing_pose",
                     "lang", "subtasks", "segmentation", "view_frame", "workspace_frames", "lifted_object"):
            with pytest.raises(GroundTruthAccess, match=f"'{name}'"):
                getattr(robot, name)
            with pytest.raises(GroundTruthAccess):  # a probe with a default raises too
                getattr(robot, name, None)
        for call in (robot.oracle_act, robot.oracle_place, robot.oracle_extra, lambda: robot.route_pose(0)):
            with pytest.raises(GroundTruthAccess):
                call()
        with pytest.raises(GroundTruthAccess, match="planning grid"):
            robot.navigate(env.base, grid=None)  # the env's default grid is its ground truth
        with pytest.raises(GroundTruthAccess):
            robot.base = np.zeros(3)
        out = robot.step(CENTRE, CENTRE)
        assert isinstance(out, ActionOutcome) and not hasattr(out, "tsr")
        # the labelled oracle options open only what they name
        hands = RobotInterface(env, oracle_hands=True)
        with pytest.raises(GroundTruthAccess):
            hands.route_pose(0)
        routes = RobotInterface(env, annotated_routes=True)
        assert np.allclose(routes.route_pose(-1), env.standing_pose(env.spec.place_workspace))
        with pytest.raises(GroundTruthAccess):
            routes.oracle_act()


@pytest.mark.skipif(CROSS_TASK not in TASKS, reason="task not registered")
def test_a_learned_episode_runs_on_the_bare_interface_and_a_peek_at_ground_truth_raises() -> None:
    spec = _spec("F")
    grid = cached_scene_map(spec.scene, OvmmAgent().embedder)
    with OvmmEnv(spec.name, "test", 0) as env:
        env.reset()
        model = _CentreModel()
        episode = OvmmAgent(model=model).run(RobotInterface(env), grid=grid, max_steps=1)
        assert episode.frames and model.langs  # it localised, drove and acted
        assert episode.tsr is None  # nothing of the evaluator's reached it
        assert all(n["truth"] is None and n["observes"] is None for n in episode.navigation)
        assert all(f.lifted is None for f in episode.frames)  # what a pick lifted is the evaluator's

    class _Peeking(OvmmAgent):
        def _choose(self, robot, pick_obs, place_obs, lang, **kw):
            robot.observed_workspace()  # "am I at the right workspace?" -- the simulator's answer
            return super()._choose(robot, pick_obs, place_obs, lang, **kw)

    with OvmmEnv(spec.name, "test", 0) as env:
        env.reset()
        with pytest.raises(GroundTruthAccess, match="observed_workspace"):
            _Peeking(model=_CentreModel()).run(env, grid=grid, max_steps=1)  # an OvmmEnv is wrapped too


@pytest.mark.skipif(CROSS_TASK not in TASKS, reason="task not registered")
def test_arrival_is_the_drive_and_the_ground_truth_is_only_recorded() -> None:
    """A wrong map region does not stop the learned agent: it acts where it arrived, and the record
    says (from the evaluator's ground truth) that the view did not hold the workspace."""
    from lovmm.mapping.query import localize

    spec = _spec("F")
    grid = cached_scene_map(spec.scene, OvmmAgent().embedder)
    with OvmmEnv(spec.name, "test", 0) as env:
        env.reset()
        agent = OvmmAgent(model=_CentreModel())
        episode_queries = {}
        wrong = localize(grid, spec.workspaces[-1], start_xy=env.base[:2])  # the place workspace's region
        episode_queries[agent.parse(env.instruction)[0].workspace] = wrong

        class _Misled(OvmmAgent):
            def _go(self, robot, phrase, episode, judge, role_index):
                episode.queries.update(episode_queries)  # the pick phrase is misread as the place region
                return super()._go(robot, phrase, episode, judge, role_index)

        episode = _Misled(model=_CentreModel()).run(env, grid=grid, max_steps=1)
        first = episode.navigation[0]
        assert first["arrived"] is True and first["observes_truth"] is False and first["localised"] is False
        assert episode.frames  # it acted on what it saw
        assert episode.localized[first["workspace"]] is False


class _OracleHandsModel:
    """A model stand-in played by the oracle (the test holds the env): the oracle's move at each call,
    the oracle's extra step on the place workspace. It records the phrase of every call."""

    def __init__(self, env) -> None:
        self.env, self.langs = env, []

    def act(self, pick_obs, place_obs, lang):
        self.langs.append(lang)
        if place_obs is not None:
            return {"pick_pose": np.zeros(7), "place_pose": self.env.oracle_place()}
        ws = self.env.observed_workspace()
        if ws is not None and ws.name == self.env.spec.pick_workspace:
            pick, place = self.env.oracle_act()
            return {"pick_pose": pick, "place_pose": place}
        return dict(zip(("pick_pose", "place_pose"), self.env.oracle_extra()))


@pytest.mark.parametrize("letter", ["C", "D", "N", "P"])
def test_the_phrase_at_step_k_is_the_demos_phrase_at_step_k(letter) -> None:
    """Tasks whose environment issues a new instruction per step: evaluation hands the model the
    phrase the demonstration recorded at the same step (it used to repeat the first step's)."""
    spec = _spec(letter)
    if spec.name not in TASKS:
        pytest.skip("task not registered")
    grid = cached_scene_map(spec.scene, OvmmAgent().embedder)
    for seed in range(4):
        steps, meta = household_episode(spec.name, "train", seed, grid=grid)
        if meta.get("failure") is None and len({s.lang for s in steps}) > 1:
            break
    else:
        if letter in ("C", "D"):
            pytest.fail(f"{letter}: no demo of seeds 0-3 has more than one phrase")
        seed = 0
        steps, meta = household_episode(spec.name, "train", seed, grid=grid)
    demo_langs = [s.lang for s in steps]
    with OvmmEnv(spec.name, "train", seed) as env:
        env.reset()
        model = _OracleHandsModel(env)
        episode = OvmmAgent(model=model).run(env, grid=grid)
    # one act() per frame, and one more for a cross step's place (made on the place image, same phrase)
    assert [f.lang for f in episode.frames] == demo_langs
    assert list(dict.fromkeys(model.langs)) == list(dict.fromkeys(demo_langs))
    assert len(episode.instructions) == episode.n_steps
    if letter in ("C", "D"):
        assert len(set(episode.instructions)) > 1  # the instruction changed between steps


def test_the_oracle_demos_hold_the_extra_step() -> None:
    spec = _spec("C")  # two objects to the box on the chair: the episode goes on after the first place
    grid = cached_scene_map(spec.scene, OvmmAgent().embedder)
    steps, meta = household_episode(spec.name, "train", 0, grid=grid)
    kinds = [r["kind"] for r in meta["ovmm"]]
    assert meta["tsr"] == pytest.approx(1.0)
    assert "extra" in kinds and kinds[0] == "cross"
    extra = next(r for r in meta["ovmm"] if r["kind"] == "extra")
    assert extra["ok"] is True
    # an extra step is one image: the place workspace's, for both pick and place
    i = extra["step"]
    assert steps[i].pick_obs is steps[i].place_obs


def test_the_record_names_what_each_pick_lifted_beside_the_step() -> None:
    """The evaluator records the object each step's pick lifted (None when it lifted nothing): the
    oracle's lifts are the phrase's objects; a pick on the bare floor lifts nothing."""
    from lovmm.eval.episodes import build_policy
    from lovmm.eval.ovmm import run_ovmm_episode

    rec, _ = run_ovmm_episode(CROSS_TASK, "test", 0, build_policy("oracle"))
    lifted = [s for s in rec["steps"] if s["pick_ok"]]
    assert lifted and all(s["lifted"] and s["lifted"].split()[-1] in s["lang"] for s in lifted)  # "brown block(s)"
    with OvmmEnv(CROSS_TASK, "test", 0) as env:
        env.reset()
        agent = OvmmAgent(model=_CentreModel())
        episode = agent.run(env, grid=cached_scene_map(_spec("F").scene, agent.embedder), max_steps=1)
        frame = episode.frames[0]
        assert (frame.lifted is None) == (not frame.pick_ok)
