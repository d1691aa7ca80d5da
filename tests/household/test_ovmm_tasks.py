"""The 16 OVMM tasks: registration, Table V instructions, the oracle with ground-truth navigation."""

from __future__ import annotations

import numpy as np
import pytest

from lovmm.data.episode import load_episode, save_episode, step_to_sample
from lovmm.demos.household import generate_ovmm_episode
from lovmm.demos.oracle import run_oracle
from lovmm.lang import parse_instruction
from lovmm.lang.places import could_name, could_name_all
from lovmm.nav import plan_and_drive
from lovmm.registry import SCENES, TASKS
from lovmm.sim import poses
from lovmm.sim.household_env import OvmmEnv
from lovmm.sim.ovmm_tasks import OvmmError, household_instruction, is_ovmm_task
from lovmm.task_table import TASK_TABLE
from tests.household.conftest import spec_params

PAPER_NAMES = [
    "bedroom-sofa-pack-boxes", "bedroom-sofa-pack-google-group", "bedroom-sofa-chair-pack-google-seq",
    "bedroom-sofa-chair-assemble-kits", "livingroom-carpet-bed-pack-shapes", "livingroom-carpet-bed-put-block-in-bowl",
    "livingroom-carpet-bed-pack-shapes-6dof", "livingroom-carpet-bed-put-block-in-bowl-6dof",
    "guestroom-bed-table-organize-bottles", "laundry-bathroom-basket-pack-shoes", "officeroom-table-corner-tidy-food",
    "livingroom-carpet-corner-stack-cups", "bedroom-ground-drawer-sort-toys", "kitchen-livingroom-basket-table-put-towels",
    "bedroom-ground-drawer-sort-toys-6dof", "kitchen-livingroom-basket-table-put-towels-6dof",
]

# One manipulation phrase per family, as the tabletop tasks word them (the interface's examples).
PHRASES = {
    "A": "pack all the red blocks to the brown box", "B": "pack all the rubber duck to the brown box",
    "C": "pack the rubber duck to the brown box", "D": "put the letter r shape to the letter r shape hole",
    "E": "put the star to the brown box", "F": "put the red blocks to the blue bowl",
    "G": "put the star to the brown box", "H": "put the red blocks to the blue bowl",
    "I": "pack all the supplement bottles to the brown wood box", "J": "pack the boots to the black basket",
    "K": "toss the food boxes to the grey trash bin", "L": "stack the green cups",
    "M": "pick the teddy bear to the blue bin", "N": "take the red towel and put it on the blue plate",
    "O": "pick the teddy bear to the blue bin", "P": "take the red towel and put it on the blue plate",
}


def test_all_sixteen_registered_under_the_paper_names() -> None:
    assert [s.name for s in TASK_TABLE] == PAPER_NAMES
    assert [s.letter for s in TASK_TABLE] == list("ABCDEFGHIJKLMNOP")
    for s in TASK_TABLE:
        assert s.name in TASKS and is_ovmm_task(s.name) and TASKS.get(s.name).spec is s
        assert s.scene in SCENES
    assert not is_ovmm_task("sofa-pack-boxes")


@pytest.mark.parametrize("spec", TASK_TABLE, ids=lambda s: s.letter)
def test_table_v_instruction_parses_back(spec) -> None:
    phrase = PHRASES[spec.letter]
    for verb in spec.verbs:
        text = household_instruction(spec, phrase, verb)
        assert text.split()[0] == verb
        subtasks = parse_instruction(text)
        # the place phrases as said ("the bedroom sofa"), one per workspace, each able to mean its workspace
        phrases = tuple(s.workspace for s in subtasks)
        assert could_name_all(phrases, spec.workspaces), (text, phrases)
        if verb == spec.verbs[0]:  # the model hears in the house what it heard on the tabletop
            assert all(s.manipulation == phrase for s in subtasks), (text, subtasks)


def test_table_v_wording() -> None:
    by = {s.letter: s for s in TASK_TABLE}
    assert household_instruction(by["A"], PHRASES["A"]) == "pack all the red blocks on the bedroom sofa to the brown box"
    assert household_instruction(by["K"], PHRASES["K"], "put") == (
        "put the food boxes on the office room desk to the grey trash bin in the corner")
    assert household_instruction(by["L"], PHRASES["L"]) == (
        "stack the green cups from the living room carpet to the living room corner")
    assert household_instruction(by["N"], PHRASES["N"]) == (
        "take the red towel from the kitchen pantry basket and put it on the blue plate on the living room table")
    assert household_instruction(by["I"], PHRASES["I"], "pick") == (
        "pick all the supplement bottles from the bed to the brown wood box on the table in the guest room")


@pytest.mark.parametrize("spec", spec_params())
def test_oracle_with_ground_truth_navigation_solves(spec) -> None:
    for seed in (0, 1):
        with OvmmEnv(spec.name, "train", seed) as env:
            env.reset()
            assert env.observed_workspace() is None or env.observed_workspace().name in env.layout.workspaces
            assert env.instruction != env.lang and parse_instruction(env.instruction)
            episode = run_oracle(env)
            assert episode.localized, (spec.name, seed)
            assert episode.tsr == pytest.approx(1.0), (spec.name, seed, episode.record)
            roles = [r["role"] for r in episode.record]
            assert set(roles) == ({"pick-place"} if spec.place_workspace is None else {"pick", "place"})
            assert len(env.driven) > 2  # it drove from the random start


def test_demo_records_subtasks_and_writes_the_tabletop_format(tmp_path) -> None:
    spec = next(s for s in TASK_TABLE if s.tabletop in TASKS and s.place_workspace is not None)
    out = None
    for seed in range(5):
        out = generate_ovmm_episode(spec.name, "train", seed)
        if out is not None:
            break
    assert out is not None
    steps, meta = out
    assert meta["task"] == spec.name and meta["tsr"] == pytest.approx(1.0) and meta["scene"] == spec.scene
    d_i = meta["ovmm"]
    assert len(d_i) == 2 * len(steps)
    for entry in d_i:
        assert entry["instruction"] and entry["workspace"] in spec.workspaces and len(entry["target"]) == 3
    assert [e["workspace"] for e in d_i[:2]] == list(spec.workspaces)
    path = tmp_path / spec.name / "train" / "000000.npz"
    save_episode(path, steps, meta)
    data = load_episode(path)
    sample = step_to_sample(data, 0)
    assert sample["pick_img"].shape == (4, 320, 160) and sample["lang"] == steps[0].lang
    assert 0 <= sample["pick_px"][0] < 320 and 0 <= sample["place_px"][1] < 160


def test_same_seed_same_episode() -> None:
    spec = next(s for s in TASK_TABLE if s.tabletop in TASKS)
    starts = []
    for _ in range(2):
        with OvmmEnv(spec.name, "val", 7) as env:
            env.reset()
            starts.append((env.base.copy(), env.instruction))
    assert np.allclose(starts[0][0], starts[1][0]) and starts[0][1] == starts[1][1]


def test_env_rejects_bad_input_and_unobserved_actions() -> None:
    with pytest.raises(OvmmError, match="unknown OVMM task 'castle'.*bedroom-sofa-pack-boxes"):
        OvmmEnv("castle")
    with pytest.raises(OvmmError, match="unknown split"):
        OvmmEnv("bedroom-sofa-pack-boxes", "dev")
    with pytest.raises(OvmmError, match="unknown view 'bird'; choose robot .* or workspace-gt"):
        OvmmEnv("bedroom-sofa-pack-boxes", view="bird")
    spec = next(s for s in TASK_TABLE if s.tabletop in TASKS)
    # the ground-truth-frame view (an oracle) has no frame to offer when the robot faces no workspace
    with OvmmEnv(spec.name, "test", 0, view="workspace-gt") as env:
        env.reset()
        stand = env.standing_pose(spec.pick_workspace)
        away = np.array([stand[0], stand[1], stand[2] + np.pi])
        env.reset(start_pose=away)  # back to the workspace
        assert env.observed_workspace() is None and env.view == "workspace-gt"
        with pytest.raises(OvmmError, match="faces no workspace"):
            env.observe()
        res = env.pick(np.array([0.0, 0.0, 0.05, 0, 0, 0, 1]))
        assert not res.ok and "faces no workspace" in res.reason
        res = env.place(np.array([0.0, 0.0, 0.05, 0, 0, 0, 1]))
        assert not res.ok and "not holding" in res.reason
    # the robot's own view always shows what is in front of it: here, the floor behind it
    with OvmmEnv(spec.name, "test", 0) as env:
        env.reset(start_pose=away)
        obs = env.observe()
        assert env.view == "robot" and obs.color.shape == (320, 160, 3)
        assert not np.isin(env.segmentation(), list(env.world.objects)).any()  # none of the task's objects
        res = env.pick(np.array([0.0, 0.0, 0.05, 0, 0, 0, 1]))
        assert not res.ok and "nothing attached" in res.reason and env.n_steps == 1
        with pytest.raises(OvmmError, match="the oracle picks on the bedroom sofa; the robot faces no workspace"):
            env.oracle_act()


def test_navigation_avoids_obstacles_and_reports_unreachable_goals() -> None:
    spec = next(s for s in TASK_TABLE if s.tabletop in TASKS)
    with OvmmEnv(spec.name, "test", 1) as env:
        env.reset()
        goal = env.standing_pose(spec.pick_workspace)
        nav = plan_and_drive(env, goal)
        assert nav.ok and np.allclose(env.base, goal)  # the controller stands exactly on the pose
        blocked = env.grid.blocked(0.2)
        for xy in nav.path:
            assert not blocked[env.grid.world_to_cell(xy)]
        inside_wall = np.array([-0.05, 1.0, 0.0])
        bad = plan_and_drive(env, inside_wall)
        assert not bad.ok and "no path" in bad.reason
        assert np.allclose(env.base, goal)  # it did not move


def test_household_demos_layout_labels_and_resume(tmp_path) -> None:
    import json

    from lovmm.demos.make import main, make_demos
    from lovmm.sim.demos import split_seed

    task = "livingroom-carpet-bed-put-block-in-bowl"
    doc = make_demos("F", "val", 2, tmp_path, progress=False, nav="gt")  # a letter names the OVMM task
    folder = tmp_path / task / "val"
    index = json.loads((folder / "index.json").read_text())
    assert index == doc and index["task"] == task and len(index["episodes"]) == 2
    assert (index["kind"], index["view"], index["nav"], index["embedder"]) == ("household", "robot", "gt", None)
    for e in index["episodes"]:
        assert e["seed"] in {split_seed("val", i) for i in range(10)}
        data = load_episode(folder / e["file"])
        meta = json.loads(str(data["meta_json"]))
        assert len(data["lang"]) == e["n_steps"] and e["tsr"] == pytest.approx(1.0)
        assert (meta["view"], meta["nav"], meta["kind"]) == ("robot", "gt", "household")
        record = json.loads((folder / e["record"]).read_text())
        assert record["ovmm"][0]["workspace"] == "living room carpet" and record["instruction"] == e["instruction"]
    before = (folder / index["episodes"][0]["file"]).stat().st_mtime_ns
    make_demos(task, "val", 2, tmp_path, progress=False, nav="gt")  # resumes: files kept
    assert (folder / index["episodes"][0]["file"]).stat().st_mtime_ns == before
    with pytest.raises(Exception, match="holds demos made with .*'nav': 'gt'.* not .*'workspace-gt'"):
        make_demos(task, "val", 3, tmp_path, progress=False, nav="gt", view="workspace-gt")
    (folder / index["episodes"][1]["record"]).unlink()  # an episode without its D_i record is redone
    make_demos(task, "val", 2, tmp_path, progress=False, nav="gt")
    assert (folder / index["episodes"][1]["record"]).is_file()
    assert main(["--task", "castle", "--split", "val", "--n", "1", "--out", str(tmp_path)]) == 2
    assert main(["--task", "sofa-pack-boxes", "--split", "val", "--n", "1", "--out", str(tmp_path), "--nav", "map"]) == 2


def test_household_demos_are_deterministic(tmp_path) -> None:
    from lovmm.demos.household import household_episode

    files = []
    for name in ("a", "b"):
        steps, meta = household_episode("bedroom-sofa-chair-assemble-kits", "train", 3, nav="gt")
        assert meta["tsr"] == pytest.approx(1.0) and steps
        save_episode(tmp_path / f"{name}.npz", steps, meta)
        files.append((tmp_path / f"{name}.npz").read_bytes())
    assert files[0] == files[1]


def test_household_demos_navigate_with_the_map(tmp_path) -> None:
    """The robot drives from a random start with the map's standing poses, and records what it saw there."""
    import json

    from lovmm.demos.make import make_demos

    task = "guestroom-bed-table-organize-bottles"  # a small scene: its map builds in a second or two
    doc = make_demos("I", "train", 1, tmp_path, progress=False, embedder="semantic")
    assert (doc["nav"], doc["embedder"], doc["view"]) == ("map", "semantic", "robot")
    folder = tmp_path / task / "train"
    record = json.loads((folder / doc["episodes"][0]["record"]).read_text())
    stands = {w.name: w.standing_pose for w in _layout_workspaces("guest-room")}
    for entry in record["ovmm"]:
        target = np.array(entry["target"])
        # the phrase as said ("the bed"); the scene's workspace it meant is the oracle's record beside it
        assert entry["localized"] and entry["truth"] in stands and could_name(entry["workspace"], entry["truth"])
        # the map's standing pose, not the scene's: near it, but not the same numbers
        assert np.hypot(*(target[:2] - stands[entry["truth"]][:2])) < 0.3
    assert record["path_length_m"] > 1.0 and record["tsr"] == pytest.approx(1.0)
    data = load_episode(folder / doc["episodes"][0]["file"])
    assert data["pick_color"].shape[1:] == (320, 160, 3) and len(data["lang"]) == doc["episodes"][0]["n_steps"]


def _layout_workspaces(scene: str):
    from lovmm.sim.world import World

    with World() as world:
        return list(SCENES.build(scene).load(world.cid).workspaces.values())


def test_malformed_poses_raise_and_change_nothing() -> None:
    # a pose that is not a pose is the caller's bug (as in TabletopEnv.step), not a lost step
    task = "livingroom-carpet-bed-put-block-in-bowl"
    with OvmmEnv(task, "test", 0) as env:
        env.reset()
        plan_and_drive(env, env.standing_pose("living room carpet"))
        with pytest.raises(ValueError, match="pick pose must be 7 finite numbers"):
            env.pick(np.full(7, np.nan))
        assert env.n_steps == 0 and env.held is None
        pick_pose, place_pose = env.oracle_act()
        assert env.pick(pick_pose).ok and env.held is not None
        plan_and_drive(env, env.standing_pose("balcony bed"))
        with pytest.raises(ValueError, match="place pose must be 7 finite numbers"):
            env.place(np.array([0.0, 0.0, 0.1]))
        assert env.held is not None and env.n_steps == 0
        res = env.place(place_pose)
        assert res.ok and env.held is None and env.n_steps == 1 and res.tsr > 0


def _held_in_tool(env: OvmmEnv) -> np.ndarray:
    return poses.multiply(poses.invert(env.robot.tool_pose()), env.world.pose(env.held))


def test_object_is_held_at_the_suction_contact_and_rides_along() -> None:
    # Two picks of the same object along the same axis, one commanded 4 cm below the contact:
    # the cup stops where it touches, so the object hangs the same way from the tool both times.
    task = "livingroom-carpet-bed-put-block-in-bowl"
    held = []
    for dz in (0.0, -0.04):
        with OvmmEnv(task, "test", 0) as env:
            env.reset()
            plan_and_drive(env, env.standing_pose("living room carpet"))
            pick_pose, _ = env.oracle_act()
            pick_pose = pick_pose.copy()
            pick_pose[2] += dz
            res = env.pick(pick_pose)
            assert res.ok and res.reason == "holding" and env.n_steps == 0
            rel = _held_in_tool(env)
            plan_and_drive(env, env.standing_pose("balcony bed"))
            assert np.allclose(_held_in_tool(env), rel, atol=1e-5)  # carried with the parked tool
            held.append(rel)
    assert np.allclose(held[0][:3], held[1][:3], atol=1e-4)


def test_a_place_facing_no_workspace_drops_the_object_where_the_robot_stands() -> None:
    task = "livingroom-carpet-bed-put-block-in-bowl"
    for view in ("workspace-gt", "robot"):
        with OvmmEnv(task, "test", 0, view=view) as env:
            env.reset()
            plan_and_drive(env, env.standing_pose("living room carpet"))
            pick_pose, place_pose = env.oracle_act()
            assert env.pick(pick_pose).ok
            body = env.held
            plan_and_drive(env, env.start)
            assert env.observed_workspace() is None
            if view == "robot":  # the robot's view is wherever it looks: a place off that area drops it
                place_pose = poses.make_pose([0.0, 0.6, 0.05])
            res = env.place(place_pose)
            assert not res.ok and "dropped" in res.reason
            assert ("faces no workspace" if view == "workspace-gt" else "outside the view") in res.reason
            assert env.held is None and env.n_steps == 1
            rest = env.world.pose(body)
            assert np.hypot(*(rest[:2] - env.base[:2])) < 0.5 and rest[2] < 0.2  # on the floor by the robot
