"""Demonstration datasets and the ``DemoDataModule`` that feeds ``lovmm fit`` from demo folders.

Layout on disk (written by ``lovmm demos``; household demos of an OVMM task and tabletop demos
have the same format)::

    ROOT/<task>/<split>/<seed:06d>.npz       one episode (lovmm.data.episode)
    ROOT/<task>/<split>/index.json           {"task", "split", "episodes": [{"seed", "file", "lang", "tsr", "n_steps"}]}

One training sample per (episode, step). The demos come from one or more *sources*, each a
folder with its tasks and number of demos per task: ``root`` + ``tasks`` + ``n_demos`` is one
source, ``sources: [{root, tasks, n_demos}, ...]`` mixes several (household demos from one
folder, tabletop demos from another). A task is its name: the same name in two sources is one
task whose episodes are those of both (a household task and its tabletop version have different
names, so they are two tasks).

Multi-task sampling (``sampling``), with T tasks, E_t episodes of task t and S_e steps of episode e:

- ``cliport``: CLIPort's multi-task sampling (its ``RavensMultiTaskDataset``): a task uniformly,
  then one of its episodes uniformly, then one of that episode's steps uniformly;
  P(step s of episode e of task t) = 1/T * 1/E_t * 1/S_e. The paper trains this way;
- ``uniform``: every (episode, step) sample equally likely, 1/N (*not* CLIPort's: tasks with
  longer episodes or more demos get more samples);
- ``task-balanced``: a task uniformly, then any of its samples uniformly, 1/T * 1/N_t (long
  episodes of a task weigh more than its short ones).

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset, IterableDataset, WeightedRandomSampler, get_worker_info

from lovmm import geometry
from lovmm.core.observation import Step, observation_to_image
from lovmm.data.augment import AugmentationSpec, build_augmentation
from lovmm.data.episode import EpisodeFileError, load_episode, step_to_sample
from lovmm.data.resolution import block_factor, fine_place_images, reduce_episode, reduce_steps
from lovmm.errors import LovmmError

log = logging.getLogger(__name__)

SAMPLING_MODES = ("cliport", "uniform", "task-balanced")


class DemoConfigError(LovmmError, ValueError):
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


@dataclass(frozen=True)
class DemoSource:
    """One demo folder: its tasks and how many demos of each to read (``None``: all of them)."""

    root: Path
    tasks: tuple[str, ...]
    n_demos: int | None = None
    n_val_demos: int | None = None


_SOURCE_KEYS = ("root", "tasks", "n_demos", "n_val_demos")


def check_sources(sources: Sequence[Any]) -> list[DemoSource]:
    """``[{root, tasks, n_demos[, n_val_demos]}, ...]`` (or DemoSource objects) -> sources; one error line if malformed."""
    if isinstance(sources, (str, bytes)) or not isinstance(sources, Sequence) or not sources:
        raise DemoConfigError(f"sources must be a non-empty list of {{root, tasks, n_demos}}, got {sources!r}")
    out = []
    for i, src in enumerate(sources):
        if isinstance(src, DemoSource):
            out.append(src)
            continue
        if not isinstance(src, dict) or "root" not in src or "tasks" not in src or set(src) - set(_SOURCE_KEYS):
            raise DemoConfigError(
                f"sources[{i}] must be a mapping with root and tasks (and optionally n_demos, n_val_demos), got {src!r}"
            )
        tasks = [src["tasks"]] if isinstance(src["tasks"], str) else list(src["tasks"])
        if not tasks:
            raise DemoConfigError(f"sources[{i}] ({src['root']}) lists no tasks")
        n = src.get("n_demos")
        n_val = src.get("n_val_demos")
        for key, v in (("n_demos", n), ("n_val_demos", n_val)):
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 1):
                raise DemoConfigError(f"sources[{i}].{key} must be null or a positive integer, got {v!r}")
        out.append(DemoSource(Path(src["root"]), tuple(str(t) for t in tasks), n, n_val))
    return out


class DemoDataset(Dataset):
    """One sample per (episode, step) of the demos of several tasks and sources, read lazily with an episode cache.

    ``DemoDataset(root, tasks, n_demos=...)`` reads one folder; ``DemoDataset(sources=[...])``
    several (see the module docs). ``tasks`` is the list of distinct task names in the order
    first seen; ``item_task`` / ``item_episode`` give each sample's task and episode index.
    """

    def __init__(
        self,
        root: str | Path | None = None,
        tasks: Sequence[str] | None = None,
        split: str = "train",
        n_demos: int | None = None,
        augmentations: AugmentationSpec = None,
        cache_episodes: int | None = None,
        seed: int = 0,
        image_shape: Sequence[int] | None = None,
        sources: Sequence[Any] | None = None,
        use_val_counts: bool = False,
        place_fine_shape: Sequence[int] | None = None,
    ) -> None:
        """``n_demos`` per task (the first ones of each index; ``None`` = all); ``image_shape``: see the module docs.

        ``place_fine_shape``: also give each sample ``place_fine``, the place image at this finer
        resolution (for an SE(3) head that reads one, ``se3-local`` with ``fine_shape``).

        ``use_val_counts``: each source's ``n_val_demos`` instead of its ``n_demos`` (the val split).
        ``cache_episodes``: episodes kept in memory (default: all of them when ``image_shape``
        reduces them as they load, they are small then; else 8).
        """
        if sources is None:
            if not tasks:
                raise DemoConfigError("DemoDataset needs at least one task")
            sources = [DemoSource(Path(root if root is not None else "data/demos"), tuple(tasks), n_demos, n_demos)]
        elif root is not None or tasks:
            raise DemoConfigError("give DemoDataset either root and tasks or sources, not both")
        self.sources = check_sources(sources)
        self.image_shape = check_image_shape(image_shape)
        self.place_fine_shape = check_image_shape(place_fine_shape)
        self.root = self.sources[0].root
        self.split = split
        self.seed = int(seed)
        self.augment = build_augmentation(augmentations)
        self.cache_episodes = max(1, int(cache_episodes)) if cache_episodes is not None else None
        self._cache: OrderedDict[Path, dict[str, np.ndarray]] = OrderedDict()
        self.tasks: list[str] = []
        self.files: list[Path] = []
        self.file_task: list[int] = []  # task index of each episode file
        self.items: list[tuple[int, int]] = []  # (file index, step)
        self.item_task: list[int] = []  # task index of each item
        for src in self.sources:
            n = src.n_val_demos if use_val_counts else src.n_demos
            for task in src.tasks:
                if task not in self.tasks:
                    self.tasks.append(task)
                ti = self.tasks.index(task)
                episodes = read_index(src.root, task, split)["episodes"]
                if n is not None:
                    if len(episodes) < n:
                        raise DemoConfigError(
                            f"{src.root / task / split} has {len(episodes)} demos, {n} asked for; "
                            f"generate more with `lovmm demos --task {task} --split {split} --n {n}`"
                        )
                    episodes = episodes[:n]
                for ep in episodes:
                    path = src.root / task / split / ep["file"]
                    if not path.is_file():
                        raise EpisodeFileError(
                            f"demo file {path} is listed in its index.json but does not exist; rerun `lovmm demos`"
                        )
                    if path in self.files:
                        continue  # the same folder given twice: its episodes count once
                    fi = len(self.files)
                    self.files.append(path)
                    self.file_task.append(ti)
                    for t in range(int(ep["n_steps"])):
                        self.items.append((fi, t))
                        self.item_task.append(ti)
        if not self.items:
            where = ", ".join(str(s.root) for s in self.sources)
            raise DemoConfigError(f"no demonstration steps for tasks {self.tasks} in {where} ({split})")
        if self.image_shape is not None or self.place_fine_shape is not None:
            self._episode(self.files[0])  # a size that does not reduce to image_shape fails here, not in a worker

    @property
    def item_episode(self) -> list[int]:
        """The episode (file index) of each item."""
        return [fi for fi, _ in self.items]

    def sample_probabilities(self, sampling: str) -> np.ndarray:
        """P(item) under a sampling mode (see the module docs); sums to 1."""
        if sampling not in SAMPLING_MODES:
            raise DemoConfigError(f"unknown sampling '{sampling}'; known: {', '.join(SAMPLING_MODES)}")
        n = len(self.items)
        task = np.asarray(self.item_task)
        if sampling == "uniform":
            return np.full(n, 1.0 / n)
        n_tasks = len(set(self.item_task))
        if sampling == "task-balanced":
            per_task = np.bincount(task, minlength=len(self.tasks)).astype(np.float64)
            return 1.0 / (n_tasks * per_task[task])
        episode = np.asarray(self.item_episode)
        steps = np.bincount(episode, minlength=len(self.files)).astype(np.float64)
        # episodes with at least one step, per task
        eps = np.bincount(np.asarray(self.file_task)[steps > 0], minlength=len(self.tasks)).astype(np.float64)
        return 1.0 / (n_tasks * eps[task] * steps[episode])

    def __len__(self) -> int:
        return len(self.items)

    def samples_per_task(self) -> list[int]:
        """Number of samples of each task, in ``tasks`` order."""
        return np.bincount(self.item_task, minlength=len(self.tasks)).tolist()

    def _episode(self, path: Path) -> dict[str, np.ndarray]:
        data = self._cache.get(path)
        if data is None:
            data = load_episode(path)
            if self.place_fine_shape is not None:
                try:
                    data = {**data, **fine_place_images(data, self.place_fine_shape, f"demo file {path}")}
                except ValueError as exc:
                    raise DemoConfigError(f"{exc}; place_fine_shape must divide the rendered size") from None
            if self.image_shape is not None:
                try:
                    data = reduce_episode(data, self.image_shape, f"demo file {path}")
                except ValueError as exc:
                    raise DemoConfigError(f"{exc}; give DemoDataModule the image_shape of the model") from None
            self._cache[path] = data
            while len(self._cache) > (self.cache_episodes or (len(self.files) if self.image_shape else 8)):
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
        if self.place_fine_shape is not None:
            sample["place_fine"] = observation_to_image(data["place_fine_color"][t], data["place_fine_height"][t])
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
    """Demos of one or many tasks from one or more folders (or generated on the fly), n per task, sampled
    CLIPort's way, uniformly or task-balanced (see the module docs)."""

    def __init__(
        self,
        root: str | None = None,
        tasks: list[str] | str | None = None,
        n_demos: int | None = None,
        n_val_demos: int | None = None,
        sampling: str = "cliport",
        samples_per_epoch: int | None = None,
        augmentations: list[str | dict[str, Any]] | None = None,
        batch_size: int = 8,
        num_workers: int = 0,
        cache_episodes: int | None = None,
        on_the_fly: bool = False,
        episodes_per_epoch: int = 64,
        seed: int = 0,
        image_shape: tuple[int, int] | None = None,
        sources: list[dict[str, Any]] | None = None,
        place_fine_shape: tuple[int, int] | None = None,
    ) -> None:
        """``root``: the demo folder (default ``data/demos``); ``tasks``: task names; ``n_demos``: demos
        per task (None = all).

        ``sources``: several demo folders instead, ``[{root, tasks, n_demos, n_val_demos}, ...]``
        (``root`` and ``tasks`` must then be null; a source without ``n_demos`` /
        ``n_val_demos`` takes the module's).

        ``image_shape``: (rows, cols) the demos are block-reduced to as they are loaded (the
        model's ``image_shape``; an integer fraction of the demos' size), ``None``: as rendered.
        ``place_fine_shape``: samples also carry ``place_fine``, the place image at this finer
        size, for an SE(3) head that reads one (the demo data configs take it from
        ``model.se3.fine_shape``; ``None``: not needed).

        ``samples_per_epoch`` defaults to the number of training samples. Validation reads the
        ``val`` folders (``n_val_demos`` per task) and is skipped when none exist; on the fly it
        generates ``n_val_demos`` (default 4) fixed val episodes per task.
        """
        super().__init__()
        if sampling not in SAMPLING_MODES:
            raise DemoConfigError(f"unknown sampling '{sampling}'; known: {', '.join(SAMPLING_MODES)}")
        self.save_hyperparameters()
        if sources is not None:
            if root is not None or tasks is not None:
                raise DemoConfigError(
                    "give DemoDataModule either root and tasks (one demo folder) or sources (several), not both; "
                    "set root and tasks to null when sources is given"
                )
            if on_the_fly:
                raise DemoConfigError("on_the_fly generates demos of tasks; it takes tasks, not sources")
            self.sources = [
                DemoSource(src.root, src.tasks, n_demos if src.n_demos is None else src.n_demos,
                           n_val_demos if src.n_val_demos is None else src.n_val_demos)
                for src in check_sources(sources)
            ]
        else:
            if tasks is None:
                raise DemoConfigError("DemoDataModule needs tasks (or sources: [{root, tasks, n_demos}, ...])")
            task_list = [tasks] if isinstance(tasks, str) else list(tasks)
            if not task_list:
                raise DemoConfigError("DemoDataModule needs at least one task")
            self.sources = [DemoSource(Path(root if root is not None else "data/demos"), tuple(task_list),
                                       n_demos, n_val_demos)]
        self.root = self.sources[0].root
        self.tasks = list(dict.fromkeys(t for src in self.sources for t in src.tasks))
        self.n_demos = n_demos
        self.n_val_demos = n_val_demos
        self.sampling = sampling
        self.samples_per_epoch = samples_per_epoch
        self.augmentations = augmentations
        self.batch_size = int(batch_size)
        self.num_workers = int(num_workers)
        self.cache_episodes = None if cache_episodes is None else int(cache_episodes)
        self.on_the_fly = bool(on_the_fly)
        self.episodes_per_epoch = int(episodes_per_epoch)
        self.seed = int(seed)
        self.image_shape = check_image_shape(image_shape)
        self.place_fine_shape = check_image_shape(place_fine_shape)
        if self.on_the_fly and self.place_fine_shape is not None:
            raise DemoConfigError(
                "place_fine_shape (an SE(3) head reading a finer place image) works with demo files, not on_the_fly; "
                "write the demos with `lovmm demos` first"
            )
        self.train_set: Dataset | None = None
        self.val_set: Dataset | None = None
        self.test_set: Dataset | None = None

    # -- datasets -------------------------------------------------------------------------
    def _files_dataset(self, split: str, augment: bool) -> DemoDataset:
        return DemoDataset(
            split=split,
            augmentations=self.augmentations if augment else None,
            cache_episodes=self.cache_episodes,
            seed=self.seed,
            image_shape=self.image_shape,
            sources=self.sources,
            use_val_counts=split != "train",
            place_fine_shape=self.place_fine_shape,
        )

    def _has_split(self, split: str) -> bool:
        return all((src.root / t / split / "index.json").is_file() for src in self.sources for t in src.tasks)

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
            self.train_set = self._files_dataset("train", augment=True)
            log.info(
                "demos: %d training samples from %d episodes of %d source(s); per task %s; sampling %s",
                len(self.train_set),
                len(self.train_set.files),
                len(self.sources),
                dict(zip(self.train_set.tasks, self.train_set.samples_per_task())),
                self.sampling,
            )
        if stage in (None, "fit", "validate"):
            self.val_set = self._files_dataset("val", augment=False) if self._has_split("val") else None
            if self.val_set is None:
                where = ", ".join(str(src.root) for src in self.sources)
                log.warning("demos: no val folders under %s for %s; validation is skipped", where, self.tasks)
        if stage in ("test", "predict"):
            split = "test" if self._has_split("test") else "val"
            self.test_set = self._files_dataset(split, augment=False)

    def sample_weights(self) -> torch.Tensor:
        """Per-sample probabilities of the training sampler (``DemoDataset.sample_probabilities``)."""
        assert isinstance(self.train_set, DemoDataset)
        return torch.as_tensor(self.train_set.sample_probabilities(self.sampling), dtype=torch.float64)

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
    """The share of training samples each task gets under a sampling mode, from its sample counts.

    ``cliport`` and ``task-balanced`` give every task with samples the same share; ``uniform``
    gives each its share of the samples.
    """
    counts = np.asarray(counts, dtype=np.float64)
    if sampling == "uniform":
        return (counts / counts.sum()).tolist()
    if sampling in ("task-balanced", "cliport"):
        present = counts > 0
        return (present / present.sum()).tolist()
    raise DemoConfigError(f"unknown sampling '{sampling}'; known: {', '.join(SAMPLING_MODES)}")


__all__ = [
    "SAMPLING_MODES",
    "DemoConfigError",
    "DemoDataModule",
    "DemoDataset",
    "DemoSource",
    "EpochDataLoader",
    "OnTheFlyDemoDataset",
    "check_image_shape",
    "check_sources",
    "expected_task_shares",
    "observation_to_image",
    "read_index",
    "steps_to_samples",
]
