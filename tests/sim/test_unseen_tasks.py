"""The unseen tasks I-P: registration, language, splits, TSR accounting, 6-DoF targets, object generators.

The registry-parametrised tests in test_tasks.py reset, observe and solve every task with its
oracle; these tests check what is specific to the unseen tasks, mostly by moving objects by
hand and reading the TSR (geometry only, no rollouts), so they are fast.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pybullet as p
import pytest

from lovmm import geometry
from lovmm.registry import TASKS
from lovmm.sim import objects, poses
from lovmm.sim import unseen_objects as uo
from lovmm.sim.env import TabletopEnv
from lovmm.sim.tasks import basket_pack_shoes, carpet_corner_stack_cups, ground_drawer_sort_toys
from lovmm.sim.world import World

CONTAINER_NAMES = "|".join(n for n, _, _ in uo.STORAGE_CONTAINERS)
LANGUAGE = {
    "bed-table-organize-bottles": r"(pack|put|pick) all the supplement bottles to the brown wood box",
    "basket-pack-shoes": r"(pack|put|pick) the (boots|sneakers|slippers|sandals|high heels) to the black basket",
    "desk-corner-tidy-food": r"(toss|put|pick) the food boxes to the grey trash bin",
    "carpet-corner-stack-cups": r"stack the [a-z]+ cups",
    "ground-drawer-sort-toys": rf"(pick|pack|take) the toy [a-z]+( and the toy [a-z]+)? to the ({CONTAINER_NAMES})",
    "basket-table-put-towels": r"(take|put|pick) the [a-z]+ towel and put it on the [a-z]+ plate",
}
LANGUAGE["ground-drawer-sort-toys-6dof"] = LANGUAGE["ground-drawer-sort-toys"]
LANGUAGE["basket-table-put-towels-6dof"] = LANGUAGE["basket-table-put-towels"]
UNSEEN_TASKS = tuple(LANGUAGE)
PACKING_TASKS = (
    "bed-table-organize-bottles",
    "basket-pack-shoes",
    "desk-corner-tidy-food",
    "ground-drawer-sort-toys",
)


def _env(task: str, seed: int = 0, split: str = "train") -> TabletopEnv:
    env = TabletopEnv(task, split, seed)
    env.reset()
    return env


def _in_container_pose(env: TabletopEnv, obj, container, xy=(0.0, 0.0), dz: float = 0.0) -> np.ndarray:
    """World pose that rests ``obj`` on ``container``'s floor at local ``xy`` (raised by ``dz``)."""
    local = poses.make_pose([xy[0], xy[1], obj.bottom + 0.002 + dz])
    return poses.multiply(env.world.pose(container.body), local)


def test_unseen_tasks_registered_and_marked_unseen():
    assert set(UNSEEN_TASKS) <= set(TASKS.names())
    for name in UNSEEN_TASKS:
        cls = TASKS.get(name)
        assert cls.unseen and cls.place_surface is not None and cls.place_surface != cls.pick_surface


@pytest.mark.parametrize("task", UNSEEN_TASKS)
def test_language_is_the_manipulation_phrase_and_names_the_targets(task):
    for seed in (0, 1):
        with _env(task, seed) as env:
            lang = env.lang
            assert re.fullmatch(LANGUAGE[task], lang), f"{task}: {lang!r}"
            t = env.task
            assert t.n_targets >= 1 and env.max_steps == t.n_targets + t.extra_steps
            if task == "basket-pack-shoes":
                kind = lang.split(" the ", 1)[1].split(" to ")[0]
                shoes = [o for o in env.world.objects.values() if o.kind == "shoe"]
                # the category word covers every shoe of that kind, and only those
                assert {o.body for o in shoes if o.attrs["category"] == kind} == {o.body for o in t.targets}
                assert len({o.attrs["category"] for o in shoes}) >= 2
            if task.startswith("ground-drawer-sort-toys"):
                for toy in t.targets:
                    assert toy.name in lang
                    assert sum(o.name == toy.name for o in env.world.objects.values()) == 1
                assert lang.endswith(t.target.name) and len(t.containers) == 3
                assert len({c.name for c in t.containers}) == 3
            if task.startswith("basket-table-put-towels"):
                towel, plate = t.pairs[0]
                assert f"the {towel.color} towel" in lang and f"the {plate.color} plate" in lang
            if task == "carpet-corner-stack-cups":
                assert all(c.color == t.color for c in t.targets) and t.color in t.bases


def test_towel_language_moves_on_to_the_next_pair():
    for seed in range(12):
        with _env("basket-table-put-towels", seed) as env:
            t = env.task
            if len(t.pairs) < 2:
                continue
            first = env.lang
            towel, plate = t.pairs[0]
            env.world.set_pose(towel.body, _in_container_pose(env, towel, plate))
            assert env.lang == t.pair_lang[1] != first or t.pair_lang[0] == t.pair_lang[1]
            return
    pytest.fail("no seed in 0..11 gave two towel-plate pairs")


def test_train_split_draws_only_seen_kinds_and_colours():
    for seed in range(4):
        with _env("basket-pack-shoes", seed, "train") as env:
            kinds = {o.attrs["category"] for o in env.world.objects.values() if o.kind == "shoe"}
            assert kinds <= set(basket_pack_shoes.SEEN_SHOE_KINDS)
        with _env("ground-drawer-sort-toys", seed, "val") as env:
            kinds = {o.name for o in env.world.objects.values() if o.kind == "toy"}
            assert kinds <= set(ground_drawer_sort_toys.SEEN_TOY_KINDS)
        with _env("carpet-corner-stack-cups", seed, "train") as env:
            assert {o.color for o in env.world.objects.values() if o.kind == "cup"} <= set(
                objects.SEEN_COLORS
            )
    unseen_kinds = set()
    for seed in range(8):
        with _env("basket-pack-shoes", seed, "test") as env:
            unseen_kinds |= {o.attrs["category"] for o in env.world.objects.values() if o.kind == "shoe"}
    assert unseen_kinds - set(basket_pack_shoes.SEEN_SHOE_KINDS), (
        "the test split never showed an unseen shoe kind"
    )


def test_same_seed_same_scene_other_seed_other_scene():
    def layout(seed):
        with _env("desk-corner-tidy-food", seed) as env:
            return env.lang, np.concatenate([env.world.pose(b) for b in sorted(env.world.objects)])

    a, b, c = layout(3), layout(3), layout(4)
    assert a[0] == b[0] and np.array_equal(a[1], b[1])
    assert a[1].shape != c[1].shape or not np.allclose(a[1], c[1])


@pytest.mark.parametrize("task", PACKING_TASKS)
def test_packing_tsr_counts_volume_inside_the_container_only(task):
    with _env(task, 2) as env:
        t = env.task
        assert env.tsr == 0.0
        total = sum(o.volume for o in t.targets)
        obj, container = t.targets[0], t.target_container[0]
        ix, _, h = container.inner
        # Just outside the wall, at floor height: not inside.
        env.world.set_pose(
            obj.body, _in_container_pose(env, obj, container, (ix + 0.03 + obj.size[0] / 2, 0.0))
        )
        assert env.tsr == 0.0
        # Floating high above the interior: not inside either.
        env.world.set_pose(obj.body, _in_container_pose(env, obj, container, dz=h + 0.1))
        assert env.tsr == 0.0
        # Resting in its slot: its share of the total volume.
        env.world.set_pose(obj.body, t.slot_pose(obj, container, t.slots[0]))
        env.world.settle()
        assert env.tsr == pytest.approx(obj.volume / total)
        # A distractor in the container changes nothing.
        others = [
            o for o in env.world.objects.values() if o.graspable and o.body not in {x.body for x in t.targets}
        ]
        if others:
            d = others[0]
            env.world.set_pose(d.body, _in_container_pose(env, d, container, dz=0.15))
            assert env.tsr == pytest.approx(obj.volume / total)


def test_toys_in_the_wrong_container_do_not_count():
    with _env("ground-drawer-sort-toys", 1) as env:
        t = env.task
        toy = t.targets[0]
        wrong = next(c for c in t.containers if c is not t.target)
        env.world.set_pose(toy.body, _in_container_pose(env, toy, wrong))
        assert uo.object_in_container(env.world, toy, wrong) and env.tsr == 0.0
        env.world.set_pose(toy.body, _in_container_pose(env, toy, t.target))
        total = sum(o.volume for o in t.targets)
        assert env.tsr == pytest.approx(toy.volume / total)


def test_cup_counts_only_stacked_upright_on_its_colour():
    with _env("carpet-corner-stack-cups", 0) as env:
        t = env.task
        cup = t.targets[0]
        right = t.bases[t.color]
        wrong = next(b for c, b in t.bases.items() if c != t.color)

        def on(base, tilt=0.0, dx=0.0):
            bp = env.world.pose(base.body)
            q = geometry.quat_from_euler(tilt, 0.0, 0.0)
            env.world.set_pose(cup.body, poses.make_pose(bp[:3] + [dx, 0, uo.CUP_HEIGHT + 0.001], q))

        on(wrong)
        assert env.tsr == 0.0
        on(right, dx=0.03)  # hanging off the side of the right cup
        assert env.tsr == 0.0
        on(right, tilt=math.radians(40))
        assert env.tsr == 0.0
        on(right)
        assert env.tsr == pytest.approx(1.0 / len(t.targets))
        env.world.settle()  # and it stays there
        assert env.tsr == pytest.approx(1.0 / len(t.targets))


def test_towel_counts_only_on_its_plate():
    with _env("basket-table-put-towels", 0) as env:
        t = env.task
        towel, plate = t.pairs[0]
        total = sum(tw.volume for tw, _ in t.pairs)
        wrong = next(pl for pl in t.plates if pl is not plate)
        env.world.set_pose(towel.body, _in_container_pose(env, towel, wrong))
        assert env.tsr == 0.0
        env.world.set_pose(towel.body, _in_container_pose(env, towel, plate, (plate.inner[0] + 0.02, 0.0)))
        assert env.tsr == 0.0
        env.world.set_pose(towel.body, _in_container_pose(env, towel, plate))
        assert env.tsr == pytest.approx(towel.volume / total)
        distractors = [tw for tw in t.towels if tw not in [x for x, _ in t.pairs]]
        env.world.set_pose(distractors[0].body, _in_container_pose(env, distractors[0], plate, dz=0.03))
        assert env.tsr == pytest.approx(towel.volume / total)


def _tilt_and_raise(env: TabletopEnv, body: int) -> tuple[float, float, float]:
    local = env.place_ws.to_local(env.world.pose(body))
    roll, pitch, _ = geometry.euler_from_quat(local[3:])
    lo, _ = p.getAABB(body, physicsClientId=env.world.cid)
    return float(roll), float(pitch), float(lo[2] - env.place_ws.pose[2])


@pytest.mark.parametrize("task", ["ground-drawer-sort-toys-6dof", "basket-table-put-towels-6dof"])
def test_6dof_targets_are_fixed_tilted_and_raised_within_limits(task):
    tilts, raises = [], []
    for seed in range(4):
        with _env(task, seed) as env:
            t = env.task
            targets = [t.target] if task.startswith("ground") else [pl for _, pl in t.pairs]
            others = [
                c for c in (t.containers if task.startswith("ground") else t.plates) if c not in targets
            ]
            for c in targets:
                roll, pitch, low = _tilt_and_raise(env, c.body)
                assert abs(roll) <= math.pi / 4 + 1e-6 and abs(pitch) <= math.pi / 4 + 1e-6
                assert -0.001 <= low <= 0.10 + 0.005
                assert c.fixed and p.getDynamicsInfo(c.body, -1, physicsClientId=env.world.cid)[0] == 0.0
                tilts.append(max(abs(roll), abs(pitch)))
                raises.append(low)
            for c in others:
                roll, pitch, low = _tilt_and_raise(env, c.body)
                assert abs(roll) < 1e-6 and abs(pitch) < 1e-6 and low < 0.002
    assert max(tilts) > 0.3 and max(raises) > 0.02


def test_tilted_container_oracle_keeps_roll_pitch_in_range():
    with _env("ground-drawer-sort-toys-6dof", 0) as env:
        c_roll, c_pitch, _ = _tilt_and_raise(env, env.task.target.body)
        pick, place = env.oracle_act()
        roll, pitch, _ = geometry.euler_from_quat(place[3:])
        assert abs(roll - c_roll) < 0.05 and abs(pitch - c_pitch) < 0.05
        assert env.step(pick, place).ok and env.tsr > 0


# -- object generators and layout helpers ----------------------------------------------------

GENERATORS = {
    "supplement bottle": lambda w, r, pose: uo.supplement_bottle(w, r, pose),
    "shoe": lambda w, r, pose: uo.shoe(w, r, pose, "high heels"),
    "boot": lambda w, r, pose: uo.shoe(w, r, pose, "boots"),
    "food box": lambda w, r, pose: uo.food_box(w, r, pose),
    "cup": lambda w, r, pose: uo.plant_cup(w, pose, "green"),
    "toy": lambda w, r, pose: uo.toy(w, r, pose, "toy car"),
    "airplane": lambda w, r, pose: uo.toy(w, r, pose, "toy airplane"),
    "towel": lambda w, r, pose: uo.towel(w, r, pose, "red"),
}


@pytest.mark.parametrize("kind", sorted(GENERATORS))
def test_generated_objects_rest_stably_where_their_extents_say(kind):
    with World("tiny") as world:
        objects.make_box_body(world, poses.make_pose([0, 0, -0.05]), np.array([1, 1, 0.1]), "gray", mass=0)
        rng = np.random.default_rng(0)
        obj = GENERATORS[kind](world, rng, poses.make_pose([0, 0, 0.2]))
        world.set_pose(obj.body, poses.make_pose([0, 0, obj.bottom + 0.001], poses.yaw_quat(0.4)))
        world.settle()
        pose = world.pose(obj.body)
        lo, hi = p.getAABB(obj.body, physicsClientId=world.cid)
        assert pose[2] == pytest.approx(obj.bottom, abs=0.003)  # resting where `bottom` says
        assert hi[2] - lo[2] == pytest.approx(obj.size[2], abs=0.004)
        up = poses.rotate(pose[3:], np.array([0.0, 0.0, 1.0]))
        assert up[2] > math.cos(math.radians(3)), "the object tipped over"
        assert 0 < obj.volume < float(np.prod(obj.size)) + 1e-9 and obj.graspable


def test_containers_have_interiors_that_hold_things():
    with World("tiny") as world:
        rng = np.random.default_rng(0)
        bin_ = uo.trash_bin(world, poses.make_pose([0, 0, 0.008]))
        box = uo.brown_wood_box(world, poses.make_pose([1, 0, 0.008]))
        bottle = uo.supplement_bottle(world, rng, poses.make_pose([0, 0, 0.06]))
        assert uo.object_in_container(world, bottle, bin_) and not uo.object_in_container(world, bottle, box)
        world.set_pose(
            bottle.body, poses.make_pose([0.15, 0.15, 0.06])
        )  # inside the square, outside the circle
        assert not uo.object_in_container(world, bottle, bin_)
        with pytest.raises(ValueError, match="no interior"):
            uo.point_in_container(world, bottle, np.zeros(3))


def test_shelf_pack_fits_without_overlap_or_says_none():
    footprints = [(0.08, 0.05), (0.07, 0.045), (0.05, 0.03), (0.03, 0.03)]
    slots = uo.shelf_pack(0.15, 0.12, footprints)
    assert slots is not None
    rects = [uo._rect_corners(x, y, yaw, hx, hy) for (x, y, yaw), (hx, hy) in zip(slots, footprints)]
    for i in range(len(rects)):
        assert np.all(np.abs(rects[i][:, 0]) <= 0.15 + 1e-9) and np.all(np.abs(rects[i][:, 1]) <= 0.12 + 1e-9)
        for j in range(i):
            assert not uo.rects_overlap(rects[i], rects[j])
    assert uo.shelf_pack(0.05, 0.05, [(0.08, 0.01)]) is None
    assert uo.layered_pack(0.1, 0.06, [(0.09, 0.05)] * 2, max_layers=1) is None
    assert [s[3] for s in uo.layered_pack(0.1, 0.06, [(0.09, 0.05)] * 2, max_layers=2)] == [0, 1]


def test_bad_generator_input_fails_with_one_clear_error():
    with World("tiny") as world:
        rng = np.random.default_rng(0)
        with pytest.raises(ValueError, match="unknown shoe kind 'clogs'"):
            uo.shoe(world, rng, poses.make_pose([0, 0, 0.1]), "clogs")
        with pytest.raises(ValueError, match="unknown colour 'mauve'"):
            uo.towel(world, rng, poses.make_pose([0, 0, 0.1]), "mauve")
        with pytest.raises(ValueError, match="at most 16 parts"):
            uo.build_compound(
                world, [uo.Part(p.GEOM_BOX, (0.01, 0.01, 0.01))] * 17, poses.make_pose([0, 0, 0]), 0.1
            )
        with pytest.raises(ValueError, match="unknown surface style"):
            uo.decorate_surface(world, poses.make_pose([0, 0, 0]), geometry.default_bounds(), "marble", rng)
    assert carpet_corner_stack_cups.CarpetCornerStackCups.unseen
