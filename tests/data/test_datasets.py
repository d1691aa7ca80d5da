"""DemoDataModule: demo folders of several tasks and sources, n per task, the sampling modes (CLIPort's, uniform,
task-balanced) and their sampled task/episode/step shares, clear errors, on the fly."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import torch

from lovmm import geometry as g
from lovmm.core.atomic import atomic_write_json
from lovmm.core.observation import Observation, Step
from lovmm.data.datasets import (
    DemoConfigError,
    DemoDataModule,
    DemoDataset,
    EpochDataLoader,
    OnTheFlyDemoDataset,
    expected_task_shares,
)
from lovmm.data.episode import EpisodeFileError, save_episode

SHAPE = (32, 16)  # small images: the module does not care about the size


def random_steps(n_steps: int, seed: int, lang: str) -> list[Step]:
    rng = np.random.default_rng(seed)
    b = g.default_bounds((0.5, 0.0), z0=0.0)
    steps = []
    for _ in range(n_steps):
        obs = Observation(
            color=rng.integers(0, 255, (*SHAPE, 3), dtype=np.uint8),
            height=(rng.random(SHAPE) * 0.05).astype(np.float32),
            bounds=b,
        )
        pick_px = (int(rng.integers(SHAPE[0])), int(rng.integers(SHAPE[1])))
        place_px = (int(rng.integers(SHAPE[0])), int(rng.integers(SHAPE[1])))
        pick = np.r_[g.pixel_to_xyz(pick_px, 0.02, b), g.quat_from_euler(0, 0, rng.uniform(-3, 3))]
        place = np.r_[g.pixel_to_xyz(place_px, 0.05, b), g.quat_from_euler(0.1, -0.1, rng.uniform(-3, 3))]
        steps.append(Step(obs, obs, pick, place, lang))
    return steps


def write_demos(root: Path, task: str, split: str, n: int, n_steps: int, first_seed: int = 0) -> None:
    folder = root / task / split
    episodes = []
    for i in range(n):
        seed = first_seed + i
        lang = f"{task} instruction {seed}"
        steps = random_steps(n_steps, seed, lang)
        name = f"{seed:06d}.npz"
        save_episode(folder / name, steps, {"task": task, "split": split, "seed": seed, "tsr": 1.0, "lang": lang})
        episodes.append({"seed": seed, "file": name, "lang": lang, "tsr": 1.0, "n_steps": n_steps})
    atomic_write_json(folder / "index.json", {"task": task, "split": split, "episodes": episodes})


@pytest.fixture()
def demo_root(tmp_path: Path) -> Path:
    # task-a: 4 demos x 3 steps = 12 samples; task-b: 2 demos x 1 step = 2 samples (imbalanced)
    write_demos(tmp_path, "task-a", "train", 4, 3)
    write_demos(tmp_path, "task-b", "train", 2, 1, first_seed=100)
    write_demos(tmp_path, "task-a", "val", 1, 2, first_seed=1000)
    write_demos(tmp_path, "task-b", "val", 1, 2, first_seed=1100)
    return tmp_path


def test_one_sample_per_episode_step_and_n_per_task(demo_root):
    ds = DemoDataset(demo_root, ["task-a", "task-b"])
    assert len(ds) == 4 * 3 + 2 * 1 and ds.samples_per_task() == [12, 2]
    s = ds[0]
    assert s["pick_img"].shape == (4, *SHAPE) and s["pick_img"].dtype == np.float32
    assert s["task"] == "task-a" and s["lang"] == "task-a instruction 0"
    ds2 = DemoDataset(demo_root, ["task-a", "task-b"], n_demos=1)
    assert len(ds2) == 3 + 1
    with pytest.raises(DemoConfigError, match="has 2 demos, 5 asked for"):
        DemoDataset(demo_root, ["task-b"], n_demos=5)


def test_labels_match_the_stored_poses(demo_root):
    ds = DemoDataset(demo_root, ["task-a"])
    steps = random_steps(3, 0, "x")
    for t in range(3):
        s = ds[t]
        b = steps[t].pick_obs.bounds
        assert tuple(s["pick_px"]) == g.xyz_to_pixel(steps[t].pick_pose[:3], b)
        assert tuple(s["place_px"]) == g.xyz_to_pixel(steps[t].place_pose[:3], b)
        # roll, pitch and yaw of R_place R_pick^-1 (lovmm.data.episode)
        labels = g.quat_to_matrix(g.quat_from_euler(float(s["place_roll"]), float(s["place_pitch"]), float(s["place_yaw"])))
        expected = g.quat_to_matrix(steps[t].place_pose[3:]) @ g.quat_to_matrix(steps[t].pick_pose[3:]).T
        np.testing.assert_allclose(labels, expected, atol=1e-5)


@pytest.mark.parametrize("sampling", ["cliport", "uniform", "task-balanced"])
def test_sampling_modes_give_the_intended_task_shares(demo_root, sampling):
    dm = DemoDataModule(
        root=str(demo_root), tasks=["task-a", "task-b"], sampling=sampling, samples_per_epoch=2000, batch_size=50
    )
    dm.setup("fit")
    counts = Counter()
    for batch in dm.train_dataloader():
        counts.update(batch["task"])
    share_b = counts["task-b"] / sum(counts.values())
    expected = expected_task_shares([12, 2], sampling)[1]
    assert sum(counts.values()) == 2000
    assert share_b == pytest.approx(expected, abs=0.04)
    assert expected == pytest.approx(2 / 14 if sampling == "uniform" else 0.5)


def test_uniform_without_samples_per_epoch_is_one_shuffled_pass(demo_root):
    dm = DemoDataModule(root=str(demo_root), tasks=["task-a", "task-b"], batch_size=4, sampling="uniform")
    dm.setup("fit")
    seen = [lang for batch in dm.train_dataloader() for lang in batch["lang"]]
    assert len(seen) == 14
    val = list(dm.val_dataloader())
    assert sum(len(b["lang"]) for b in val) == 4
    assert {t for b in val for t in b["task"]} == {"task-a", "task-b"}


def test_no_val_folders_skip_validation(tmp_path):
    write_demos(tmp_path, "task-a", "train", 1, 2)
    dm = DemoDataModule(root=str(tmp_path), tasks="task-a")
    dm.setup("fit")
    assert dm.val_dataloader() == []


def test_missing_and_corrupt_files_are_named(demo_root):
    with pytest.raises(EpisodeFileError, match=r"task-c/train/index\.json does not exist"):
        DemoDataset(demo_root, ["task-a", "task-c"])
    bad = demo_root / "task-a" / "train" / "000001.npz"
    bad.write_bytes(b"not a zip file")
    ds = DemoDataset(demo_root, ["task-a"])
    with pytest.raises(EpisodeFileError, match="000001.npz is corrupt"):
        for i in range(len(ds)):
            ds[i]
    (demo_root / "task-a" / "train" / "000002.npz").unlink()
    with pytest.raises(EpisodeFileError, match="000002.npz is listed"):
        DemoDataset(demo_root, ["task-a"])
    (demo_root / "task-b" / "train" / "index.json").write_text("{not json")
    with pytest.raises(EpisodeFileError, match="malformed"):
        DemoDataset(demo_root, ["task-b"])


def test_unknown_sampling_mode():
    with pytest.raises(DemoConfigError, match="known: cliport, uniform, task-balanced"):
        DemoDataModule(root="x", tasks=["a"], sampling="balanced")


def write_lengths(root: Path, task: str, lengths: list[int], first_seed: int = 0, split: str = "train") -> None:
    """Demos of ``task`` whose episodes have these numbers of steps."""
    folder = root / task / split
    episodes = []
    for i, n_steps in enumerate(lengths):
        seed = first_seed + i
        lang = f"{task} episode {seed}"
        name = f"{seed:06d}.npz"
        save_episode(folder / name, random_steps(n_steps, seed, lang), {"task": task, "seed": seed, "lang": lang})
        episodes.append({"seed": seed, "file": name, "lang": lang, "tsr": 1.0, "n_steps": n_steps})
    atomic_write_json(folder / "index.json", {"task": task, "split": split, "episodes": episodes})


@pytest.fixture()
def uneven_root(tmp_path: Path) -> Path:
    # task-a: episodes of 1 and 5 steps; task-b: three episodes of 2 steps each
    write_lengths(tmp_path, "task-a", [1, 5])
    write_lengths(tmp_path, "task-b", [2, 2, 2], first_seed=10)
    return tmp_path


def test_cliport_sampling_is_a_task_then_an_episode_then_a_step(uneven_root):
    ds = DemoDataset(uneven_root, ["task-a", "task-b"])
    p = {mode: ds.sample_probabilities(mode) for mode in ("cliport", "uniform", "task-balanced")}
    for probs in p.values():
        assert probs.sum() == pytest.approx(1.0)
    # items: a0 (1 step), a1 (5 steps), b0, b1, b2 (2 steps each)
    assert p["cliport"].tolist() == pytest.approx([1 / 4] + [1 / 20] * 5 + [1 / 12] * 6)
    assert p["task-balanced"].tolist() == pytest.approx([1 / 12] * 6 + [1 / 12] * 6)
    assert p["uniform"].tolist() == pytest.approx([1 / 12] * 12)


def test_cliport_sampling_gives_the_sampled_task_episode_and_step_shares(uneven_root):
    dm = DemoDataModule(root=str(uneven_root), tasks=["task-a", "task-b"], sampling="cliport",
                        samples_per_epoch=6000, batch_size=200)
    dm.setup("fit")
    tasks, episodes, steps = Counter(), Counter(), Counter()
    for batch in dm.train_dataloader():
        tasks.update(batch["task"])
        episodes.update(batch["lang"])
    total = sum(tasks.values())
    assert total == 6000
    assert tasks["task-a"] / total == pytest.approx(0.5, abs=0.03)
    # within task-a both episodes are equally likely although one has 5 times the steps of the other
    assert episodes["task-a episode 0"] / total == pytest.approx(0.25, abs=0.03)
    assert episodes["task-a episode 1"] / total == pytest.approx(0.25, abs=0.03)
    for seed in (10, 11, 12):
        assert episodes[f"task-b episode {seed}"] / total == pytest.approx(1 / 6, abs=0.03)
    # within an episode every step is equally likely: the 5 steps of task-a's long episode
    ds = dm.train_set
    sampler = dm.train_dataloader().sampler
    for i in sampler:
        fi, t = ds.items[i]
        if ds.files[fi].name == "000001.npz" and ds.tasks[ds.item_task[i]] == "task-a":
            steps[t] += 1
    n = sum(steps.values())
    assert n > 1000 and set(steps) == set(range(5))
    assert all(c / n == pytest.approx(0.2, abs=0.04) for c in steps.values())
    # task-balanced weighs the long episode more: 5/6 of task-a's samples
    tb = DemoDataset(uneven_root, ["task-a", "task-b"]).sample_probabilities("task-balanced")
    assert tb[1:6].sum() / tb[:6].sum() == pytest.approx(5 / 6)


def test_sources_mix_demo_folders_and_count_a_task_once_by_name(tmp_path):
    household, tabletop = tmp_path / "household", tmp_path / "tabletop"
    write_lengths(household, "livingroom-task", [2, 2, 2])
    write_lengths(tabletop, "tabletop-task", [1, 1])
    write_lengths(tabletop, "livingroom-task", [3], first_seed=50)  # more episodes of the same task elsewhere
    write_lengths(household, "livingroom-task", [1], first_seed=90, split="val")
    write_lengths(tabletop, "tabletop-task", [1], first_seed=91, split="val")
    write_lengths(tabletop, "livingroom-task", [1], first_seed=92, split="val")
    dm = DemoDataModule(root=None, tasks=None, sources=[
        {"root": str(household), "tasks": ["livingroom-task"], "n_demos": 2},
        {"root": str(tabletop), "tasks": ["tabletop-task", "livingroom-task"]},
    ], sampling="cliport", n_val_demos=1)
    dm.setup("fit")
    ds = dm.train_set
    assert ds.tasks == ["livingroom-task", "tabletop-task"]
    assert len(ds.files) == 2 + 2 + 1 and len(ds) == 2 * 2 + 2 + 3
    probs = ds.sample_probabilities("cliport")
    by_task = [probs[np.asarray(ds.item_task) == i].sum() for i in range(2)]
    assert by_task == pytest.approx([0.5, 0.5])
    # livingroom-task has 3 episodes (2 household + 1 tabletop): each 1/6 of all samples
    per_file = [probs[np.asarray(ds.item_episode) == fi].sum() for fi in range(len(ds.files))]
    assert per_file == pytest.approx([1 / 6, 1 / 6, 1 / 4, 1 / 4, 1 / 6])
    assert len(dm.val_set) == 3
    with pytest.raises(DemoConfigError, match="either root and tasks .* or sources"):
        DemoDataModule(root=str(household), tasks=["x"], sources=[{"root": str(household), "tasks": ["x"]}])
    for bad in ([], [{"root": "x"}], [{"root": "x", "tasks": ["a"], "n_demo": 3}], [{"root": "x", "tasks": []}],
                [{"root": "x", "tasks": ["a"], "n_demos": 0}], "x"):
        with pytest.raises(DemoConfigError, match="sources"):
            DemoDataModule(sources=bad)
    with pytest.raises(DemoConfigError, match="needs tasks"):
        DemoDataModule()


# --- on the fly ------------------------------------------------------------------------------


def fake_generator(task: str, split: str, seed: int):
    """A stand-in oracle: 2 steps, seeds that are multiples of 7 fail."""
    if seed % 7 == 0 and seed > 0:
        return None
    steps = random_steps(2, seed, f"{task} {split} {seed}")
    return steps, {"task": task, "split": split, "seed": seed, "tsr": 1.0, "lang": steps[0].lang}


def fake_split_seed(split: str, i: int) -> int:
    return {"train": 0, "val": 10_000, "test": 20_000}[split] + i


def on_the_fly(**kw) -> OnTheFlyDemoDataset:
    return OnTheFlyDemoDataset(
        ["task-a", "task-b"], generator=fake_generator, split_seed=fake_split_seed, **kw
    )


def test_worker_seed_ranges_are_disjoint_and_cover_the_epoch():
    ds = on_the_fly(episodes_per_epoch=10)
    for epoch in (0, 1, 2):
        ds.set_epoch(epoch)
        ranges = [set(ds.episode_indices(w, 3)) for w in range(3)]
        assert sum(len(r) for r in ranges) == 10
        assert set().union(*ranges) == set(range(epoch * 10, epoch * 10 + 10))
    ds.rank, ds.world_size = 1, 2
    ds.set_epoch(0)
    mine = set().union(*(ds.episode_indices(w, 2) for w in range(2)))
    ds.rank = 0
    theirs = set().union(*(ds.episode_indices(w, 2) for w in range(2)))
    assert not mine & theirs and mine | theirs == set(range(10))
    assert ds.task_and_seed(5) == ("task-b", 2)


def test_on_the_fly_loader_generates_new_episodes_each_epoch_in_workers():
    ds = on_the_fly(episodes_per_epoch=8, augmentations=["se2"])
    loader = EpochDataLoader(ds, batch_size=4, num_workers=2)
    epochs = []
    for _ in range(2):
        langs = [lang for batch in loader for lang in batch["lang"]]
        epochs.append(langs)
    # epoch 0: seeds 0..3 per task, all succeed -> 8 episodes x 2 steps
    assert len(epochs[0]) == 16
    # epoch 1: seeds 4..7 per task; seed 7 fails for both tasks -> 6 episodes
    assert len(epochs[1]) == 12
    assert not set(epochs[0]) & set(epochs[1])
    assert Counter(lang.split()[0] for lang in epochs[0]) == {"task-a": 8, "task-b": 8}


def test_on_the_fly_datamodule_validates_on_fixed_val_episodes(monkeypatch):
    import lovmm.data.datasets as datasets

    monkeypatch.setattr(datasets, "_default_generator", fake_generator)
    monkeypatch.setattr(datasets, "_default_split_seed", fake_split_seed)
    dm = DemoDataModule(tasks=["task-a", "task-b"], on_the_fly=True, episodes_per_epoch=4, n_val_demos=1, batch_size=2)
    dm.setup("fit")
    v1 = [lang for b in dm.val_dataloader() for lang in b["lang"]]
    v2 = [lang for b in dm.val_dataloader() for lang in b["lang"]]
    assert v1 == v2 and all(" val " in lang for lang in v1) and len(v1) == 4
    train = [lang for b in dm.train_dataloader() for lang in b["lang"]]
    assert len(train) == 8 and all(" train " in lang for lang in train)
    assert isinstance(next(iter(dm.train_dataloader()))["pick_img"], torch.Tensor)


def test_index_roundtrip_is_json(demo_root):
    index = json.loads((demo_root / "task-a" / "train" / "index.json").read_text())
    assert index["task"] == "task-a" and len(index["episodes"]) == 4


def test_image_shape_reduces_demos_as_they_are_loaded_with_exact_labels(demo_root):
    before = sorted(p.relative_to(demo_root) for p in demo_root.rglob("*"))
    full = DemoDataset(demo_root, ["task-a", "task-b"])
    small = DemoDataset(demo_root, ["task-a", "task-b"], image_shape=(16, 8))
    assert len(small) == len(full)
    for i in range(len(full)):
        a, b = full[i], small[i]
        assert b["pick_img"].shape == (4, 16, 8) and b["place_img"].shape == (4, 16, 8)
        assert b["pick_px"].tolist() == (a["pick_px"] // 2).tolist() and b["place_px"].tolist() == (a["place_px"] // 2).tolist()
        assert b["place_z"] == pytest.approx(a["place_z"]) and b["place_yaw"] == pytest.approx(a["place_yaw"])
        assert np.allclose(b["pick_img"][3], a["pick_img"][3].reshape(16, 2, 8, 2).max(axis=(1, 3)))
    dm = DemoDataModule(root=str(demo_root), tasks=["task-a", "task-b"], image_shape=[8, 4], batch_size=4)
    dm.setup("fit")
    assert next(iter(dm.train_dataloader()))["pick_img"].shape == (4, 4, 8, 4)
    assert next(iter(dm.val_dataloader()))["place_img"].shape[-2:] == (8, 4)
    assert sorted(p.relative_to(demo_root) for p in demo_root.rglob("*")) == before  # nothing written beside the demos


def test_an_image_shape_the_demos_do_not_reduce_to_is_one_error_at_setup(demo_root):
    dm = DemoDataModule(root=str(demo_root), tasks=["task-a"], image_shape=[10, 5])
    with pytest.raises(DemoConfigError, match=r"demo file .*000000.npz \(pick images\) is 32x16 pixels but the model's image_shape is 10x5") as info:
        dm.setup("fit")
    assert "\n" not in str(info.value)
    for bad in ([64], [0, 8], "big"):
        with pytest.raises(DemoConfigError, match="image_shape must be null or"):
            DemoDataModule(root=str(demo_root), tasks=["task-a"], image_shape=bad)
    with pytest.raises(DemoConfigError, match="the simulator's image is 320x160 pixels"):
        OnTheFlyDemoDataset(["task-a"], image_shape=(60, 32))


def test_on_the_fly_episodes_are_reduced_too():
    def generator(task, split, seed):
        return random_steps(2, seed, f"{task} {seed}"), {"task": task, "split": split, "seed": seed}

    samples = list(OnTheFlyDemoDataset(["task-a"], episodes_per_epoch=2, generator=generator, image_shape=(16, 8)))
    full = list(OnTheFlyDemoDataset(["task-a"], episodes_per_epoch=2, generator=generator))
    assert len(samples) == len(full) == 4
    assert all(s["pick_img"].shape == (4, 16, 8) for s in samples)
    assert [s["pick_px"].tolist() for s in samples] == [(s["pick_px"] // 2).tolist() for s in full]


def test_the_household_and_mixed_data_configs_build_a_cliport_sampled_datamodule(tmp_path):
    from lovmm.config import merge_configs

    configs = Path(__file__).resolve().parents[2] / "configs"
    tiny = configs / "tiny.yaml"
    household = merge_configs([tiny, configs / "data" / "demos_household.yaml"])["data"]["init_args"]
    assert household["sampling"] == "cliport" and len(household["tasks"]) == 8 and household["image_shape"] == [64, 32]
    mixed = merge_configs([tiny, configs / "data" / "demos_mixed.yaml"])["data"]["init_args"]
    for i, src in enumerate(mixed["sources"]):
        src["root"] = str(tmp_path / f"src{i}")
        for j, task in enumerate(src["tasks"]):
            write_lengths(Path(src["root"]), task, [1] * 10, first_seed=100 * j)
    mixed["image_shape"] = [16, 8]  # the test's demos are 32 x 16
    dm = DemoDataModule(**mixed)
    dm.setup("fit")
    assert dm.sampling == "cliport" and dm.val_set is None
    assert dm.train_set.tasks == [t for src in mixed["sources"] for t in src["tasks"]] and len(dm.train_set) == 40


def test_place_fine_shape_adds_the_place_image_at_that_size(demo_root: Path) -> None:
    """An se3-local head with fine_shape reads the place image at a finer size than the model's:
    samples carry it as place_fine, block-reduced from the same render (so the maxima agree)."""
    ds = DemoDataset(demo_root, ["task-a"], image_shape=(8, 4), place_fine_shape=(16, 8))
    s = ds[0]
    assert s["place_img"].shape == (4, 8, 4) and s["place_fine"].shape == (4, 16, 8)
    assert float(s["place_fine"][3].max()) == pytest.approx(float(s["place_img"][3].max()))
    assert "place_fine" not in DemoDataset(demo_root, ["task-a"], image_shape=(8, 4))[0]
    dm = DemoDataModule(root=str(demo_root), tasks=["task-a", "task-b"], image_shape=(8, 4), place_fine_shape=(16, 8),
                        augmentations=["se2"], batch_size=3)
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    assert tuple(batch["place_fine"].shape) == (3, 4, 16, 8)
    with pytest.raises(DemoConfigError, match="place_fine_shape must divide"):
        DemoDataset(demo_root, ["task-a"], image_shape=(8, 4), place_fine_shape=(12, 6))
    with pytest.raises(DemoConfigError, match="not on_the_fly"):
        DemoDataModule(tasks=["task-a"], on_the_fly=True, place_fine_shape=(16, 8))
