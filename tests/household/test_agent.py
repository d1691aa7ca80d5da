"""``lovmm run`` end to end with the oracle, the agent's model path, and bad input (checkpoints: tests/test_run.py)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from lovmm import run as run_mod
from lovmm.agent import OvmmAgent, RunError, task_for_instruction
from lovmm.eval.plots import strip_image
from lovmm.lang import parse_instruction
from lovmm.registry import TASKS
from lovmm.sim.household_env import OvmmEnv

needs_sofa = pytest.mark.skipif("sofa-pack-boxes" not in TASKS, reason="tabletop sofa-pack-boxes not registered")


@needs_sofa
def test_lovmm_run_with_the_oracle_writes_strip_map_and_tsr(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    rc = run_mod.main(["pack all the red blocks on the bedroom sofa to the brown box", "--scene", "bedroom-a",
                         "--out", str(out), "--seed", "2"])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "no --checkpoint given" in text and "oracle" in text
    assert "subtask 1/1: go to the 'the bedroom sofa'" in text  # the place phrase as said
    assert "(evaluator) observes 'bedroom sofa'" in text  # the scene's workspace, recorded beside it
    tsr_line = [ln for ln in text.splitlines() if ln.startswith("TSR: ")]
    assert tsr_line and float(tsr_line[-1].split()[1]) == pytest.approx(1.0)
    import imageio.v2 as imageio

    strip, mp = imageio.imread(out / "strip.png"), imageio.imread(out / "map.png")
    assert strip.shape[0] == 320 and strip.shape[1] > 160 and mp.ndim == 3
    summary = json.loads((out / "run.json").read_text())
    assert set(summary) == {*run_mod.RUN_JSON_KEYS, "argv", "command"}
    assert summary["task"] == "bedroom-sofa-pack-boxes" and summary["localized"] == {"the bedroom sofa": True}
    assert summary["checkpoint"] is None and summary["seed"] == 2 and summary["split"] == "test"
    assert summary["subtasks"][0]["workspace"] == "the bedroom sofa" and summary["tsr"] == pytest.approx(1.0)
    assert summary["command"].startswith("lovmm run 'pack all the red blocks") and "--seed 2" in summary["command"]
    assert summary["pictures"] == {"strip": str(out / "strip.png"), "map": str(out / "map.png")}
    assert len(summary["path"]) > 2


def test_lovmm_run_of_a_task_runs_its_own_instruction(tmp_path, capsys) -> None:
    from lovmm.run import run_instruction

    out = tmp_path / "own"
    summary = run_instruction(None, None, None, out, seed=0, task="livingroom-carpet-bed-put-block-in-bowl", nav="gt",
                              max_steps=1, log=None)
    assert summary["scene"] == "living-room-a" and summary["n_steps"] == 1 and "argv" not in summary
    assert summary["instruction"].startswith("put the ") and "living room carpet" in summary["instruction"]
    assert [s["workspace"] for s in summary["subtasks"]] == ["the living room carpet", "the balcony bed"]
    assert json.loads((out / "run.json").read_text()) == summary


@pytest.mark.parametrize(
    "argv, fragment",
    [
        (["pack the red blocks on the bedroom sofa to the brown box", "--scene", "castle"], "unknown scene 'castle'"),
        (["   ", "--scene", "bedroom-a"], "instruction is empty"),
        (["sing me a song", "--scene", "bedroom-a"], "could not parse the instruction"),
        (["toss the food boxes on the office room desk to the grey trash bin in the corner", "--scene", "bedroom-a"],
         "no OVMM task of scene 'bedroom-a'"),
        (["pack all the red blocks on the bedroom sofa to the brown box", "--scene", "bedroom-a", "--checkpoint",
          "/nonexistent.ckpt"], "does not exist"),
        (["pack all the red blocks on the bedroom sofa to the brown box", "--scene", "bedroom-a", "--task",
          "officeroom-table-corner-tidy-food"], "takes place in scene 'office-room'"),
        (["--scene", "bedroom-a"], "give an instruction"),
        (["pack all the red blocks on the bedroom sofa to the brown box"], "--scene"),
        (["pack all the red blocks on the bedroom sofa to the brown box", "--scene", "bedroom-a", "--max-steps", "0"],
         "step cap must be at least 1"),
        (["pack all the red blocks on the bedroom sofa to the brown box", "--scene", "bedroom-a", "--parser", "oracle9"],
         "oracle9"),
    ],
)
def test_bad_input_gives_one_clear_line(argv, fragment, capsys, tmp_path) -> None:
    rc = run_mod.main([*argv, "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc != 0
    assert len(err) == 1 and err[0].startswith("lovmm run: error: ") and fragment in err[0], err
    assert "Traceback" not in "\n".join(err)


def test_task_is_chosen_from_the_instruction() -> None:
    def pick(text: str, scene: str) -> str:
        return task_for_instruction(scene, parse_instruction(text))

    assert pick("pack all the red blocks on the bedroom sofa to the brown box", "bedroom-a") == "bedroom-sofa-pack-boxes"
    assert pick("pack all the rubber ducks on the bedroom sofa to the brown box", "bedroom-a") == \
        "bedroom-sofa-pack-google-group"
    assert pick("put the red blocks on the living room carpet to the blue bowl on the balcony bed", "living-room-a") == \
        "livingroom-carpet-bed-put-block-in-bowl"
    assert pick("put the star on the living room carpet to the brown box on the balcony bed", "living-room-a") == \
        "livingroom-carpet-bed-pack-shapes"
    assert pick("toss the food boxes on the office room desk to the grey trash bin in the corner", "office-room") == \
        "officeroom-table-corner-tidy-food"
    with pytest.raises(RunError, match="--task"):
        pick("pack the mug on the bedroom chair to the brown box on the bedroom sofa", "bedroom-a")


class _CentreModel:
    """A stand-in policy that always picks and places at the workspace centre (exercises the model path)."""

    def __init__(self) -> None:
        self.calls: list[tuple[bool, str]] = []

    def act(self, pick_obs, place_obs, lang):
        self.calls.append((place_obs is None, lang))
        centre = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0])
        return {"pick_pose": centre, "place_pose": centre}


@pytest.mark.skipif("carpet-bed-put-block-in-bowl" not in TASKS, reason="tabletop task not registered")
def test_agent_model_path_picks_then_places_on_the_second_image() -> None:
    model = _CentreModel()
    with OvmmEnv("livingroom-carpet-bed-put-block-in-bowl", "test", 0) as env:
        env.reset()
        episode = OvmmAgent(model=model, nav="gt").run(env, max_steps=2)
        assert episode.n_steps == 2 and len(episode.frames) == 2
        assert episode.localized["the living room carpet"] is True
        # a failed pick (nothing at the centre) never reaches the place workspace; a success asks again with its image
        assert model.calls and all(lang == "put the " + env.lang.split("put the ", 1)[1] for _, lang in model.calls)
        assert strip_image(episode.frames).shape[0] == 320


def test_unknown_navigation_mode_is_refused() -> None:
    with pytest.raises(RunError, match="navigation mode"):
        OvmmAgent(nav="teleport")


@needs_sofa
def test_lovmm_run_loads_a_prebuilt_map_and_refuses_another_scenes(tmp_path, capsys) -> None:
    from lovmm.mapping.builder import build_map
    from lovmm.registry import SCENES
    from lovmm.sim.world import World

    for scene, name in (("bedroom-a", "a.npz"), ("office-room", "b.npz")):
        with World() as world:
            build_map(SCENES.build(scene).load(world.cid), scene_name=scene).save(tmp_path / name)
    text = "pack all the red blocks on the bedroom sofa to the brown box"
    rc = run_mod.main([text, "--scene", "bedroom-a", "--map", str(tmp_path / "a.npz"), "--out", str(tmp_path / "r"),
                         "--max-steps", "1"])
    out = capsys.readouterr().out
    assert rc == 0 and "map: " in out and "building the map" not in out and "observes 'bedroom sofa'" in out
    rc = run_mod.main([text, "--scene", "bedroom-a", "--map", str(tmp_path / "b.npz"), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "the map is of scene 'office-room'" in err[0]


def test_a_model_whose_image_shape_does_not_divide_the_observations_is_refused(tmp_path) -> None:
    from lovmm.run import run_instruction

    class _Odd(_CentreModel):
        image_shape = (64, 48)

    with pytest.raises(RunError, match="image_shape is 64x48"):
        run_instruction("pack all the red blocks on the bedroom sofa to the brown box", "bedroom-a", _Odd(),
                        tmp_path / "r", log=None)
    assert not (tmp_path / "r").exists()


class _OracleBackedModel:
    """A stand-in model: the oracle's pick and place for the task's own step, the workspace centre for any
    other call (the extra step at the place workspace); it records what it was asked."""

    def __init__(self, env) -> None:
        self.env, self.calls = env, []

    def act(self, pick_obs, place_obs, lang):
        ws = self.env.observed_workspace()
        self.calls.append((ws.name if ws else None, place_obs is None, lang))
        if place_obs is None and ws is not None and ws.name == self.env.spec.pick_workspace:
            pick, self.place = self.env.oracle_act()
            return {"pick_pose": pick, "place_pose": self.place}
        if place_obs is not None:  # in the frame of the view the robot has now (an env without it: the oracle's own)
            place = self.env.oracle_place() if hasattr(self.env, "oracle_place") else self.place
            return {"pick_pose": np.zeros(7), "place_pose": place}
        centre = np.array([0.0, 0.0, 0.02, 0.0, 0.0, 0.0, 1.0])
        return {"pick_pose": centre, "place_pose": centre}


@pytest.mark.skipif("carpet-bed-put-block-in-bowl" not in TASKS, reason="tabletop task not registered")
@pytest.mark.parametrize("extra_step", [True, False])
def test_the_extra_pick_and_place_follows_a_cross_workspace_place_without_using_the_budget(extra_step) -> None:
    task = "livingroom-carpet-bed-put-block-in-bowl"
    with OvmmEnv(task, "test", 1) as env:
        env.reset()
        model = _OracleBackedModel(env)
        episode = OvmmAgent(model=model, nav="gt", extra_step=extra_step).run(env, max_steps=1)
        assert episode.n_steps == 1 and env.n_steps == 1  # the extra step is not counted against the budget
        first = episode.frames[0]
        assert first.kind == "cross" and first.pick_ok is True and first.place_ok is True
        if not extra_step:
            assert [f.kind for f in episode.frames] == ["cross"] and episode.extra == []
            return
        (entry,) = episode.extra
        assert entry["after_step"] == 1
        if env.tsr >= 1.0 - 1e-6 and not entry["taken"]:
            assert entry["reason"] == "the episode is over"
            return
        assert entry["taken"] is True and [f.kind for f in episode.frames] == ["cross", "extra"]
        # the extra step is chosen on one image of the place workspace, with the place subtask's phrase
        place_ws = env.spec.place_workspace
        assert model.calls[-1][:2] == (place_ws, True)
        assert model.calls[-1][2] == episode.subtasks[-1].manipulation
        extra = episode.frames[-1]
        assert extra.pick_obs is extra.place_obs and extra.pick_ok in (True, False)


@pytest.mark.skipif("carpet-bed-put-block-in-bowl" not in TASKS, reason="tabletop task not registered")
def test_an_ovmm_eval_record_says_what_was_oracle_and_where_it_failed(tmp_path) -> None:
    from lovmm.eval.episodes import OraclePolicy
    from lovmm.eval.ovmm import run_ovmm_episode

    rec, _ = run_ovmm_episode("livingroom-carpet-bed-put-block-in-bowl", "test", 2, OraclePolicy(), nav="fnr",
                              max_steps=1)
    assert rec["labels"] == {"observation": rec["labels"]["observation"], "embedder": "none", "navigation": "fnr",
                             "manipulation": "oracle", "rooms": "none", "episode_end": "benchmark"}
    assert rec["labels"]["observation"] in ("robot", "workspace-gt")
    assert rec["parse"]["ok"] is True and rec["parse"]["expected"] == 2 and len(rec["parse"]["subtasks"]) == 2
    assert [n["truth"] for n in rec["navigation"]][:2] == ["living room carpet", "balcony bed"]
    assert all(n["localised"] and n["arrived"] for n in rec["navigation"])
    assert rec["steps"][0]["kind"] == "cross" and rec["steps"][0]["pick_ok"] is True
    assert rec["extra_step"] is True and len(rec["extra_steps"]) == 1
    ph = rec["phases"]
    assert ph["parse"] and ph["localise"] and ph["navigate"] and ph["pick"] and ph["place"]
    assert ph["failed_phase"] in (None, "success")


def test_lovmm_run_takes_a_task_letter_and_records_the_oracle_options(tmp_path) -> None:
    from lovmm.run import run_instruction

    summary = run_instruction(None, None, None, tmp_path / "r", seed=0, task="F", nav="gt", max_steps=1, log=None,
                              view="workspace-gt", extra_step=False)
    assert summary["task"] == "livingroom-carpet-bed-put-block-in-bowl" and summary["view"] == "workspace-gt"
    assert summary["labels"] == {"observation": "workspace-gt", "embedder": "none", "navigation": "gt",
                                 "manipulation": "oracle", "rooms": "none", "episode_end": "benchmark"}
    assert summary["extra_step"] is False and summary["extra_steps"] == [] and summary["steps"][0]["kind"] == "cross"
    assert summary["phases"]["navigate"] is True and summary["navigation"][0]["truth"] == "living room carpet"
    with pytest.raises(RunError, match="unknown view"):
        run_instruction(None, None, None, tmp_path / "x", task="F", view="top", log=None)


def test_the_abstracts_example_finds_the_boxs_workspace_on_the_map(tmp_path, capsys) -> None:
    """'pack the bottles from the bed to the box in the guest room' (issue 11): two subtasks; the box
    has no map region of its own, so the robot goes to the surface of the guest room most likely
    holding it that is not the bed -- the table, where task I puts the box."""
    out = tmp_path / "abstract"
    rc = run_mod.main(["pack the bottles from the bed to the box in the guest room", "--task", "I", "--seed", "0",
                       "--out", str(out), "--max-steps", "1"])
    text = capsys.readouterr().out
    assert rc == 0, text
    summary = json.loads((out / "run.json").read_text())
    assert [s["workspace"] for s in summary["subtasks"]] == ["the bed", "the box in the guest room"]
    place = [n for n in summary["navigation"] if n["workspace"] == "the box in the guest room"]
    assert place and place[0]["observes"] == "guest room table" and place[0]["support_of"] == "box"
    assert summary["localized"] == {"the bed": True, "the box in the guest room": True}
    assert summary["tsr"] > 0


def test_lovmm_run_and_lovmm_eval_write_the_same_record_of_one_episode(tmp_path) -> None:
    """One episode record: run.json is lovmm eval's episode record plus what ran it (the same episode
    through both gives the same fields; only the wall time, the navigation mode's name in each
    command and the run-only fields differ)."""
    from lovmm.eval.episodes import OraclePolicy
    from lovmm.eval.ovmm import run_ovmm_episode
    from lovmm.eval.record import RUN_FIELDS
    from lovmm.run import run_instruction

    task = "livingroom-carpet-bed-put-block-in-bowl"
    summary = run_instruction(None, None, None, tmp_path / "run", seed=0, task=task, nav="gt", max_steps=2, log=None)
    record, _ = run_ovmm_episode(task, "test", 0, OraclePolicy(), nav="fnr", max_steps=2)
    assert set(summary) - set(RUN_FIELDS) == set(record)
    differ = {k for k in record if summary[k] != record[k]}
    assert differ <= {"wall_s", "nav", "labels"}, {k: (summary[k], record[k]) for k in differ - {"wall_s"}}
    assert summary["steps"] and summary["steps"] == record["steps"] and summary["tsr"] == record["tsr"]
    assert summary["labels"]["navigation"] in ("gt", "fnr") and record["labels"]["navigation"] == "fnr"


class _PixelModel(_CentreModel):
    """Acts at the centre pose but reports a corner pixel as its own choice (a model's pixel and the
    pixel its pose falls on may differ: the pictures must show the model's)."""

    def act(self, pick_obs, place_obs, lang):
        return {**super().act(pick_obs, place_obs, lang), "pick_px": (20, 30), "place_px": (40, 50)}


def test_the_strip_draws_the_models_own_pixels() -> None:
    with OvmmEnv("livingroom-carpet-bed-put-block-in-bowl", "test", 0) as env:
        env.reset()
        episode = OvmmAgent(model=_PixelModel(), nav="gt", extra_step=False).run(env, max_steps=1)
    frame = episode.frames[0]
    # the place pixel is the model's too where the place workspace was reached (None: the pick failed there)
    assert frame.pick_px == (20, 30) and frame.place_px in (None, (40, 50))
    strip = strip_image(episode.frames)
    red = np.all(strip == (255, 0, 0), axis=-1)
    rows, cols = np.nonzero(red)
    # the red pick marker is centred on the model's pixel (20, 30), not on the centre pose's pixel
    assert abs(rows.mean() - 20) < 2 and abs(cols.mean() - 30) < 2
