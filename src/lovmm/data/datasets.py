"""Demonstration datasets and the ``DemoDataModule`` that feeds ``lovmm fit`` from demo folders.

Layout on disk (written by ``lovmm demos``)::

    ROOT/<task>/<split>/<seed:06d>.npz       one episode (lovmm.data.episode)
    ROOT/<task>/<split>/index.json           {"task", "split", "episodes": [{"seed", "file", "lang", "tsr", "n_steps"}]}

One training sample per (episode, step). Multi-task sampling:

- ``uniform``: every sample equally likely (CLIPort's; tasks with longer episodes or more
  demos dominate);
- ``task-balanced``: every task equally likely, then a sample within it (the fix for the
  imbalance the paper names as a limitation).

``image_shape: [h, w]`` shows the model its demos at its own resolution: each episode is
block-reduced as it is loaded (or generated), labels mapped exactly (``lovmm.data.resolution``),
so the tiny 64 x 32 config trains on the simulator's 320 x 160 demos directly; ``None`` keeps the
demos' own size. The demo configs set it from the model they are merged with
(``image_shape: ${oc.select:model.image_shape,null}``).

``on_the_fly: true`` generates episodes with ``lovmm.sim.demos.generate_episode`` inside the
DataLoader workers instead of reading files: each worker (and each distributed rank) owns a
disjoint range of episode indices, each index maps to a seed of its split through
``lovmm.sim.demos.split_seed``, and every epoch moves on to fresh indices.
"""

from __future__ import annotations

import json
import logging
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, IterableDataset, WeightedRandomSampler, get_worker_info

from lovmm import geometry
from lovmm.data.augment import AugmentationSpec, build_augmentation
from lovmm.data.episode import EpisodeFileError, Step, load_episode, observation_to_image, step_to_sample
from lovmm.data.resolution import block_factor, reduce_episode, reduce_steps

log = logging.getLogger(__name__)

SAMPLING_MODES = ("uniform", "task-balanced")


class DemoConfigError(ValueError):
    """A DemoDataModule setting that cannot work (unknown sampling mode, no demos, ...)."""


def check_image_shape(image_shape: Sequence[int] | None) -> tuple[int, int] | None:
    """``None`` or (rows, cols) of two positive integers; anything else is a DemoConfigError."""
    if image_shape is None:
        return None
    try:
        shape = tuple(int(v) for v in image_shape)
    except (TypeError, ValueError):
        shape = ()
    if len(shape) != 2 or min(shape) < 1:
        raise DemoConfigError(f"image_shape must be null or [rows, cols] of two positive integers, got {image_shape!r}")
    return shape  # type: ignore[return-value]


def read_index(root: str | Path, task: str, split: str) -> dict[str, Any]:
    """The ``index.json`` of one task and split; missing or malformed ones raise EpisodeFileError."""
    path = Path(root) / task / split / "index.json"
    if not path.is_file():
        raise EpisodeFileError(
            f"demo index {path} does not exist; generate it with "
            f"`lovmm demos --task {task} --split {split} --n N --out {root}`"
        )
    try:
        index = json.loads(path.read_text())
        episodes = index["episodes"]
        for ep in episodes:
            ep["file"], ep["n_steps"]  # noqa: B018 - presence check
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise EpisodeFileError(
            f"demo index {path} is malformed ({type(exc).__name__}: {exc}); "
            'expected {"task", "split", "episodes": [{"seed", "file", "lang", "tsr", "n_steps"}]}'
        ) from None
    return index


class DemoDataset(Dataset):
    """One sample per (episode, step) of the demos of several tasks, read lazily with an episode cache."""

    def __init__(
        self,
        root: str | Path,
        tasks: Sequence[str],
        split: str = "train",
        n_demos: int | None = None,
        augmentations: AugmentationSpec = None,
        cache_episodes: int = 8,
        seed: int = 0,
        image_shape: Sequence[int] | None = None,
    ) -> None:
        """``n_demos`` per task (the first ones of each index; ``None`` = all); ``image_shape``: see the module docs."""
        if not tasks:
            raise DemoConfigError("DemoDataset needs at least one task")
        self.image_shape = check_image_shape(image_shape)
        self.root = Path(root)
        self.tasks = list(tasks)
        self.split = split
        self.seed = int(seed)
        self.augment = build_augmentation(augmentations)
        self.cache_episodes = max(1, int(cache_episodes))
        self._cache: OrderedDict[Path, dict[str, np.ndarray]] = OrderedDict()
        self.files: list[Path] = []
        self.items: list[tuple[int, int]] = []  # (file index, step)
        self.item_task: list[int] = []  # task index of each item
        for ti, task in enumerate(self.tasks):
            episodes = read_index(self.root, task, split)["episodes"]
            if n_demos is not None:
                if len(episodes) < n_demos:
                    raise DemoConfigError(
                        f"{self.root / task / split} has {len(episodes)} demos, {n_demos} asked for; "
                        f"generate more with `lovmm demos --task {task} --split {split} --n {n_demos}`"
                    )
                episodes = episodes[:n_demos]
            for ep in episodes:
                path = self.root / task / split / ep["file"]
                if not path.is_file():
                    raise EpisodeFileError(
                        f"demo file {path} is listed in its index.json but does not exist; rerun `lovmm demos`"
                    )
                fi = len(self.files)
                self.files.append(path)
                for t in range(int(ep["n_steps"])):
                    self.items.append((fi, t))
                    self.item_task.append(ti)
        if not self.items:
            raise DemoConfigError(f"no demonstration steps for tasks {self.tasks} in {self.root} ({split})")
        if self.image_shape is not None:
            self._episode(self.files[0])  # a size that does not reduce to image_shape fails here, not in a worker

    def __len__(self) -> int:
        return len(self.items)

    def samples_per_task(self) -> list[int]:
        """Number of samples of each task, in ``tasks`` order."""
        return np.bincount(self.item_task, minlength=len(self.tasks)).tolist()

    def _episode(self, path: Path) -> dict[str, np.ndarray]:
        data = self._cache.get(path)
        if data is None:
            data = load_episode(path)
            if self.image_shape is not None:
                try:
                    data = reduce_episode(data, self.image_shape, f"demo file {path}")
                except ValueError as exc:
                    raise DemoConfigError(f"{exc}; give DemoDataModule the image_shape of the model") from None
            self._cache[path] = data
            while len(self._cache) > self.cache_episodes:
                self._cache.popitem(last=False)
        else:
            self._cache.move_to_end(path)
        return data

    def __getitem__(self, index: int) -> dict[str, Any]:
        fi, t = self.items[index]
        data = self._episode(self.files[fi])
        if t >= len(data["lang"]):
            raise EpisodeFileError(
                f"demo file {self.files[fi]} has {len(data['lang'])} steps, its index.json says more"
            )
        sample = step_to_sample(data, t)
        sample["task"] = self.tasks[self.item_task[index]]
        rng = np.random.default_rng([self.seed, int(torch.randint(0, 2**62, ()).item())])
        return self.augment(sample, rng)


def steps_to_samples(steps: Sequence[Step], meta: dict[str, Any]) -> list[dict[str, Any]]:
    """The training samples of a freshly generated episode (as if saved and loaded)."""
    data = {
        "pick_color": np.stack([s.pick_obs.color for s in steps]),
        "pick_height": np.stack([s.pick_obs.height for s in steps]),
        "place_color": np.stack([s.place_obs.color for s in steps]),
        "place_height": np.stack([s.place_obs.height for s in steps]),
        "pick_bounds": np.stack([s.pick_obs.bounds for s in steps]),
        "place_bounds": np.stack([s.place_obs.bounds for s in steps]),
        "pick_pose": np.stack([s.pick_pose for s in steps]).astype(np.float64),
        "place_pose": np.stack([s.place_pose for s in steps]).astype(np.float64),
        "lang": np.array([s.lang for s in steps], dtype=str),
        "meta_json": np.array(json.dumps({**meta, "n_steps": len(steps)}, sort_keys=True), dtype=str),
    }
    return [step_to_sample(data, t) for t in range(len(steps))]


def _default_generator(task: str, split: str, seed: int) -> Any:
    from lovmm.sim.demos import generate_episode

    return generate_episode(task, split, seed)


def _default_split_seed(split: str, i: int) -> int:
    from lovmm.sim.demos import split_seed

    return split_seed(split, i)


class OnTheFlyDemoDataset(IterableDataset):
    """Episodes generated by the oracle inside DataLoader workers, each worker on its own seed range.

    Episode index ``i`` of task ``tasks[i % n_tasks]`` (tasks take turns: task-balanced by
    construction) uses seed ``split_seed(split, i // n_tasks)``. Worker ``w`` of ``W`` on rank
    ``r`` of ``R`` generates the indices ``i`` with ``i % (W R) == r W + w`` among the
    ``episodes_per_epoch`` of the current epoch; epoch ``e`` covers indices
    ``[e E, (e + 1) E)``, so every epoch sees new episodes. Failed oracle episodes are skipped.
    """

    def __init__(
        self,
        tasks: Sequence[str],
        split: str = "train",
        episodes_per_epoch: int = 64,
        augmentations: AugmentationSpec = None,
        seed: int = 0,
        fixed: bool = False,
        generator: Any = None,
        split_seed: Any = None,
        image_shape: Sequence[int] | None = None,
    ) -> None:
        """``fixed``: every epoch replays epoch 0 (validation); ``generator``/``split_seed`` default to lovmm.sim.demos.

        ``image_shape``: the generated episodes block-reduced to it (see the module docs).
        """
        if not tasks:
            raise DemoConfigError("OnTheFlyDemoDataset needs at least one task")
        if episodes_per_epoch < 1:
            raise DemoConfigError(f"episodes_per_epoch must be >= 1, got {episodes_per_epoch}")
        self.tasks = list(tasks)
        self.split = split
        self.episodes_per_epoch = int(episodes_per_epoch)
        self.augmentations = augmentations
        self.seed = int(seed)
        self.fixed = bool(fixed)
        self.generator = generator or _default_generator
        self.split_seed = split_seed or _default_split_seed
        self.image_shape = check_image_shape(image_shape)
        if self.image_shape is not None and generator is None:
            try:  # the simulator renders the contract's size: a mismatch fails here, not in a worker
                block_factor(geometry.IMAGE_SHAPE, self.image_shape, "the simulator's image")
            except ValueError as exc:
                raise DemoConfigError(f"{exc}; give DemoDataModule the image_shape of the model") from None
        self.epoch = -1  # advanced by EpochDataLoader.__iter__ before workers are started
        self.rank, self.world_size = 0, 1
        self.failed = 0

    def set_epoch(self, epoch: int) -> None:
        """Which block of episode indices the next iteration generates."""
        self.epoch = int(epoch)

    def episode_indices(self, worker: int, n_workers: int) -> range:
        """Episode indices this worker generates in the current epoch."""
        epoch = 0 if self.fixed else max(self.epoch, 0)
        shard = self.rank * n_workers + worker
        n_shards = self.world_size * n_workers
        start = epoch * self.episodes_per_epoch
        first = start + (shard - start) % n_shards
        return range(first, start + self.episodes_per_epoch, n_shards)

    def task_and_seed(self, index: int) -> tuple[str, int]:
        """The task and simulator seed of episode ``index``."""
        n = len(self.tasks)
        return self.tasks[index % n], int(self.split_seed(self.split, index // n))

    def __iter__(self) -> Iterator[dict[str, Any]]:
        info = get_worker_info()
        worker, n_workers = (info.id, info.num_workers) if info is not None else (0, 1)
        augment = build_augmentation(self.augmentations)
        for index in self.episode_indices(worker, n_workers):
            task, seed = self.task_and_seed(index)
            result = self.generator(task, self.split, seed)
            if result is None:  # the oracle failed: only successful episodes are demonstrations
                self.failed += 1
                continue
            steps, meta = result
            if self.image_shape is not None:
                steps = reduce_steps(steps, self.image_shape)
            rng = np.random.default_rng([self.seed, index, max(self.epoch, 0)])
            for sample in steps_to_samples(steps, {**meta, "task": task}):
                sample["task"] = task
                yield augment(sample, rng)


class EpochDataLoader(DataLoader):
    """A DataLoader that advances its on-the-fly dataset's epoch each time it is iterated."""

    def __iter__(self):  # noqa: ANN204 - DataLoader's own iterator type
        if isinstance(self.dataset, OnTheFlyDemoDataset):
            self.dataset.set_epoch(self.dataset.epoch + 1)
        return super().__iter__()


class DemoDataModule(L.LightningDataModule):
    """Demos of one or many tasks from ``root`` (or generated on the fly), n per task, uniform or task-balanced."""

    def __init__(
        self,
        root: str = "data/demos",
        tasks: list[str] | str = "carpet-bed-put-block-in-bowl",
        n_demos: int | None = None,
        n_val_demos: int | None = None,
        sampling: str = "uniform",
        samples_per_epoch: int | None = None,
        augmentations: list[str | dict[str, Any]] | None = None,
        batch_size: int = 8,
        num_workers: int = 0,
        cache_episodes: int = 8,
        on_the_fly: bool = False,
        episodes_per_epoch: int = 64,
        seed: int = 0,
        image_shape: tuple[int, int] | None = None,
    ) -> None:
        """``root``: the demo folder; ``tasks``: task names; ``n_demos``: demos per task (None = all).

        ``image_shape``: (rows, cols) the demos are block-reduced to as they are loaded (the
        model's ``image_shape``; an integer fraction of the demos' size), ``None``: as rendered.

        ``samples_per_epoch`` defaults to the number of training samples. Validation reads the
        ``val`` folders (``n_val_demos`` per task) and is skipped when none exist; on the fly it
        generates ``n_val_demos`` (default 4) fixed val episodes per task.
        """
        super().__init__()
        if sampling not in SAMPLING_MODES:
            raise DemoConfigError(f"unknown sampling '{sampling}'; known: {', '.join(SAMPLING_MODES)}")
        self.save_hyperparameters()
        self.root = Path(root)
        self.tasks = [tasks] if isinstance(tasks, str) else list(tasks)
        if not self.tasks:
            raise DemoConfigError("DemoDataModule needs at least one task")
        self.n_demos = n_demos
        self.n_val_demos = n_val_demos
        self.sampling = sampling
        self.samples_per_epoch = samples_per_epoch
        self.augmentations = augmentations
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)
        self.cache_episodes = int(cache_episodes)
        self.on_the_fly = bool(on_the_fly)
        self.episodes_per_epoch = int(episodes_per_epoch)
        self.seed = int(seed)
        self.image_shape = check_image_shape(image_shape)
        self.train_set: Dataset | None = None
        self.val_set: Dataset | None = None
        self.test_set: Dataset | None = None

    # -- datasets -------------------------------------------------------------------------
    def _files_dataset(self, split: str, n: int | None, augment: bool) -> DemoDataset:
        return DemoDataset(
            self.root,
            self.tasks,
            split=split,
            n_demos=n,
            augmentations=self.augmentations if augment else None,
            cache_episodes=self.cache_episodes,
            seed=self.seed,
            image_shape=self.image_shape,
        )

    def _has_split(self, split: str) -> bool:
        return all((self.root / t / split / "index.json").is_file() for t in self.tasks)

    def setup(self, stage: str | None = None) -> None:
        """Build the datasets the stage needs (Lightning calls it on every rank)."""
        rank, world = 0, 1
        if self.trainer is not None:
            rank, world = self.trainer.global_rank, self.trainer.world_size
        if self.on_the_fly:
            n_val = 4 if self.n_val_demos is None else self.n_val_demos
            if stage in (None, "fit"):
                self.train_set = OnTheFlyDemoDataset(
                    self.tasks, "train", self.episodes_per_epoch, self.augmentations, seed=self.seed,
                    image_shape=self.image_shape,
                )
            fixed = {"seed": self.seed, "fixed": True, "image_shape": self.image_shape}
            self.val_set = OnTheFlyDemoDataset(self.tasks, "val", n_val * len(self.tasks), None, **fixed)
            self.test_set = OnTheFlyDemoDataset(self.tasks, "test", n_val * len(self.tasks), None, **fixed)
            for ds in (self.train_set, self.val_set, self.test_set):
                if ds is not None:
                    ds.rank, ds.world_size = rank, world
            return
        if stage in (None, "fit"):
            self.train_set = self._files_dataset("train", self.n_demos, augment=True)
            log.info(
                "demos: %d training samples from %d episodes; per task %s; sampling %s",
                len(self.train_set),
                len(self.train_set.files),
                dict(zip(self.tasks, self.train_set.samples_per_task())),
                self.sampling,
            )
        if stage in (None, "fit", "validate"):
            self.val_set = self._files_dataset("val", self.n_val_demos, augment=False) if self._has_split("val") else None
            if self.val_set is None:
                log.warning("demos: no val folders under %s for %s; validation is skipped", self.root, self.tasks)
        if stage in ("test", "predict"):
            split = "test" if self._has_split("test") else "val"
            self.test_set = self._files_dataset(split, self.n_val_demos, augment=False)

    def sample_weights(self) -> torch.Tensor:
        """Per-sample probabilities of the training sampler (uniform or task-balanced)."""
        assert isinstance(self.train_set, DemoDataset)
        n = len(self.train_set)
        if self.sampling == "uniform":
            return torch.full((n,), 1.0 / n, dtype=torch.float64)
        counts = np.asarray(self.train_set.samples_per_task(), dtype=np.float64)
        n_present = int((counts > 0).sum())
        w = 1.0 / (n_present * counts[np.asarray(self.train_set.item_task)])
        return torch.as_tensor(w, dtype=torch.float64)

    # -- loaders --------------------------------------------------------------------------
    def _loader(self, dataset: Dataset, **kwargs: Any) -> DataLoader:
        cls = EpochDataLoader if isinstance(dataset, OnTheFlyDemoDataset) else DataLoader
        return cls(
            dataset,
            batch_size=self.batch_size,
            num_workers=self.num_workers,
            # on-the-fly workers must restart each epoch to pick up its new seed range
            persistent_workers=self.num_workers > 0 and not isinstance(dataset, OnTheFlyDemoDataset),
            **kwargs,
        )

    def train_dataloader(self) -> DataLoader:
        if self.train_set is None:
            self.setup("fit")
        if isinstance(self.train_set, OnTheFlyDemoDataset):
            return self._loader(self.train_set)
        n = self.samples_per_epoch or len(self.train_set)
        if self.sampling == "uniform" and self.samples_per_epoch is None:
            gen = torch.Generator().manual_seed(self.seed)
            return self._loader(self.train_set, shuffle=True, generator=gen)
        gen = torch.Generator().manual_seed(self.seed)
        sampler = WeightedRandomSampler(self.sample_weights(), num_samples=n, replacement=True, generator=gen)
        return self._loader(self.train_set, sampler=sampler)

    def val_dataloader(self) -> DataLoader | list:
        if self.val_set is None:
            return []
        return self._loader(self.val_set, shuffle=False)

    def test_dataloader(self) -> DataLoader:
        if self.test_set is None:
            self.setup("test")
        return self._loader(self.test_set, shuffle=False)

    def predict_dataloader(self) -> DataLoader:
        return self.test_dataloader()


def expected_task_shares(counts: Sequence[int], sampling: str) -> list[float]:
    """The share of training samples each task gets under a sampling mode."""
    counts = np.asarray(counts, dtype=np.float64)
    if sampling == "uniform":
        return (counts / counts.sum()).tolist()
    if sampling == "task-balanced":
        present = counts > 0
        return (present / present.sum()).tolist()
    raise DemoConfigError(f"unknown sampling '{sampling}'; known: {', '.join(SAMPLING_MODES)}")


__all__ = [
    "DemoConfigError",
    "DemoDataModule",
    "DemoDataset",
    "EpochDataLoader",
    "OnTheFlyDemoDataset",
    "check_image_shape",
    "expected_task_shares",
    "observation_to_image",
    "read_index",
    "steps_to_samples",
]
