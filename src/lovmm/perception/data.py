"""Training frames of the pixel embedder: RGB-D frames rendered in the seen scenes, labelled generically.

``render_frames`` resets OVMM episodes of the seen tasks (A-H: bedroom-a and living-room-a, with
the task's objects on their workspaces), moves the robot out of view and renders frames from
random robot-height camera poses on free floor. Each pixel's label is the generic vocabulary
name of the body it shows (``lovmm.mapping.vocabulary``: "bedroom sofa" -> "sofa", a brown box ->
"box"), from the simulator's segmentation: training supervision only, never a map-time input.
Unseen tasks (I-P) are refused unless ``allow_unseen`` is set, which only the evaluation of the
embedder does (``lovmm.eval.studies.localisation``).

Two domain randomisations, both inside the seen scenes: ``recolor`` repaints each body with a
random colour with that probability per episode; ``extra_furniture`` adds that many pieces per
episode from the scene library's furniture generators (``lovmm.sim.scenes.furniture``, flat style,
random size, colour and place on the seen rooms' free floor): tables, dressers, sinks, baskets
on shelves, rugs... -- categories the two seen scenes do not have. No frame shows an unseen
scene, its layout, its textured or uneven surfaces, or its clutter and distractor objects.

Withheld categories (``withheld``, the ``lseg-tiny-withheld`` embedder): vocabulary names that are
never a training label. The extra furniture then never builds a piece that would show one (a sink
brings its mirror, a pantry basket its shelf: ``MAKER_LABELS``), and any pixel whose generic
label is withheld is ignored (label -1, no loss; never relabelled "other", which would teach the
network that a sink is "other"), so a withheld category can only be found later through text
similarity. ``WITHHELD_UNSEEN`` are the fixtures and containers only the unseen scenes have.

``SeenFramesDataModule`` renders the train frames (split "train") and validation frames (split
"val": other episodes of the same seen tasks) on ``setup``; its dataset adds photometric
augmentation and horizontal flips to the train frames. Its ``withheld`` names are passed on.
"""

from __future__ import annotations

import logging
import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import lightning as L
import numpy as np
import torch
from torch.utils.data import DataLoader, Dataset

from lovmm.errors import LovmmError
from lovmm.mapping.camera import PinholeCamera, camera_pose, render_frame
from lovmm.mapping.vocabulary import Vocabulary, load_vocabulary
from lovmm.perception.model import RGB_MEAN, RGB_STD, frame_inputs, reduce_labels

log = logging.getLogger(__name__)

MAP_CAMERA_HEIGHT, MAP_PITCH_DEG = 1.0, 30.0  # what build_map uses; a third of the poses use exactly these
MIN_VIEW_DEPTH, MAX_TRIES = 1.0, 4  # a frame is kept when half its pixels are this far (else up to MAX_TRIES poses)


# the generic labels each extra-furniture maker can put in a frame (its clutter included)
MAKER_LABELS: dict[str, tuple[str, ...]] = {
    "table": ("table", "books", "lamp"), "basket": ("basket", "shelf"), "dresser": ("dresser",),
    "bookshelf": ("bookshelf",), "sink": ("sink", "mirror"), "rug": ("rug",), "counter": ("counter",),
    "fridge": ("fridge",), "washing machine": ("washing machine",), "chair": ("chair",), "bed": ("bed",),
    "plant": ("plant",),
}
# the fixtures and containers that only the unseen scenes (tasks I-P) have: laundry-bathroom's sink (with
# its mirror), washing machine, dryer and toilet, bedroom-b's dresser, the kitchen's pantry basket on its
# shelf. The other unseen-only categories (table, counter, bookshelf, fridge, lamp, books; monitor, mug,
# pillow and toy are no training label anyway) stay training labels of lseg-tiny-withheld.
WITHHELD_UNSEEN: tuple[str, ...] = ("sink", "dresser", "basket", "washing machine", "dryer", "toilet", "mirror",
                                    "shelf")


class PerceptionDataError(LovmmError, ValueError):
    """Bad arguments for the embedder's frames (one line saying what would be right)."""


def seen_tasks() -> tuple[str, ...]:
    """The OVMM task names of the seen tasks A-H (their scenes are the only training scenes)."""
    from lovmm.task_table import TASK_TABLE

    return tuple(t.name for t in TASK_TABLE if t.seen)


@dataclass
class FrameSet:
    """Rendered frames with per-pixel generic labels (indices into ``names``; -1 = nothing hit)."""

    rgb: np.ndarray  # (N, H, W, 3) uint8
    depth: np.ndarray  # (N, H, W) float32 metres, inf where nothing was hit
    pose: np.ndarray  # (N, 7) camera poses
    labels: np.ndarray  # (N, H, W) int16
    names: list[str]
    camera: PinholeCamera
    scenes: list[str] = field(default_factory=list)  # the scene of every frame
    withheld: tuple[str, ...] = ()  # names never used as a label (their pixels are -1)

    def __len__(self) -> int:
        return len(self.rgb)

    def label_counts(self) -> np.ndarray:
        """(len(names),) pixel count of every label."""
        lab = self.labels[self.labels >= 0].astype(np.int64)
        return np.bincount(lab, minlength=len(self.names))

    def inputs(self, i: int) -> np.ndarray:
        """(7, H / 2, W / 2) network input of frame ``i``."""
        return frame_inputs(self.rgb[i], self.depth[i], self.pose[i], self.camera.intrinsics)


def _random_rgba(rng: np.random.Generator) -> tuple[float, float, float, float]:
    import colorsys

    r, g, b = colorsys.hsv_to_rgb(rng.uniform(), rng.uniform(0.0, 0.8), rng.uniform(0.25, 0.95))
    return (float(r), float(g), float(b), 1.0)


def _free_distance(env: Any, placed: np.ndarray) -> np.ndarray:
    """Metres from every cell of the env's occupancy grid to the nearest obstacle, unknown or placed cell."""
    from scipy import ndimage

    blocked = env.grid.blocked(0.0) | placed
    return ndimage.distance_transform_edt(~blocked) * env.grid.cell_size


def check_withheld(withheld: Sequence[str], vocab: Vocabulary) -> tuple[str, ...]:
    """``withheld`` as vocabulary names (one ``PerceptionDataError`` line for a name the vocabulary lacks)."""
    out = tuple(dict.fromkeys(str(w).strip() for w in withheld))
    bad = [w for w in out if w not in vocab.names or w == vocab.other]
    if bad:
        raise PerceptionDataError(f"withheld categories must be vocabulary names other than '{vocab.other}'; "
                                  f"{', '.join(map(repr, bad))} is not (the names: {', '.join(vocab.names)})")
    return out


def add_furniture(env: Any, rng: np.random.Generator, n: int, withheld: Sequence[str] = ()) -> dict[int, str]:
    """Place ``n`` random flat-style pieces from the furniture library on the env's free floor.

    Returns the new bodies' simulator categories. Pieces go where a disk of their footprint's
    half-diagonal is free (never on the workspaces' standing poses' disks either). A maker that
    would show a ``withheld`` generic label (``MAKER_LABELS``) is never used.
    """
    from lovmm.sim.scenes import furniture as f
    from lovmm.sim.scenes.base import SceneBuilder

    b = SceneBuilder(env.world.cid, rng)
    grid = env.grid
    placed = np.zeros(grid.shape, dtype=bool)
    rows, cols = np.indices(grid.shape)
    cells_xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1)).reshape(*grid.shape, 2)
    for ws in env.layout.workspaces.values():  # keep the workspaces' own standing places clear
        sx, sy = ws.standing_pose[:2]
        placed |= np.hypot(cells_xy[..., 0] - sx, cells_xy[..., 1] - sy) < 0.45

    def wood() -> tuple[float, float, float, float]:
        return _random_rgba(rng)

    makers = [  # (what it is, how to build it at an origin and yaw, the free radius it needs)
        ("table", lambda o, y: f.table(b, "table", o, y, wood(), size=(rng.uniform(0.9, 1.6), rng.uniform(0.6, 0.9)),
                                       height=rng.uniform(0.45, 0.8), clutter=bool(rng.random() < 0.5)), 0.85),
        ("basket", lambda o, y: f.basket_shelf(b, "basket", o, y, wood(), workspace=f"basket {len(b.workspaces)}",
                                               room=""), 0.75),
        ("dresser", lambda o, y: f.cabinet(b, "dresser", o, y, (rng.uniform(0.8, 1.3), 0.5, rng.uniform(0.8, 1.0)),
                                           wood(), drawers=int(rng.integers(2, 5))), 0.7),
        ("bookshelf", lambda o, y: f.cabinet(b, "bookshelf", o, y, (1.0, 0.4, 1.8), wood(), drawers=3), 0.6),
        ("sink", lambda o, y: f.sink(b, o, y), 0.55),
        ("rug", lambda o, y: f.floor_area(b, f"rug {len(b.workspaces)}", "rug", "", o, y, wood(), style="flat",
                                          size=(rng.uniform(0.8, 1.6), rng.uniform(0.5, 1.0))), 0.0),
        ("counter", lambda o, y: f.cabinet(b, "kitchen counter", o, y, (1.6, 0.6, 0.9), wood(), drawers=2), 0.9),
        ("fridge", lambda o, y: f.cabinet(b, "fridge", o, y, (0.7, 0.7, 1.8), wood()), 0.5),
        ("washing machine", lambda o, y: f.cabinet(b, "washing machine", o, y, (0.6, 0.6, 0.85), wood()), 0.45),
        ("chair", lambda o, y: f.armchair(b, "chair", o, y, wood()), 0.75),
        ("bed", lambda o, y: f.bed(b, "bed", o, y, wood(), size=(rng.uniform(1.7, 2.0), rng.uniform(0.9, 1.4))), 1.15),
        ("plant", lambda o, y: f.plant(b, o), 0.25),
    ]
    assert [m[0] for m in makers] == list(MAKER_LABELS), "MAKER_LABELS must list every maker"
    makers = [m for m in makers if not set(MAKER_LABELS[m[0]]) & set(withheld)]
    if not makers:
        return {}
    for _ in range(int(n)):
        _, make, radius = makers[int(rng.integers(len(makers)))]
        dist = _free_distance(env, placed)
        # rugs lie on the floor: any free cell; furniture needs its footprint free
        ok = dist >= max(radius, 0.45)
        rr, cc = np.nonzero(ok)
        if not len(rr):
            continue
        i = int(rng.integers(len(rr)))
        origin = tuple(float(v) for v in cells_xy[rr[i], cc[i]])
        yaw = float(rng.integers(4)) * math.pi / 2 + float(rng.uniform(-0.2, 0.2))
        make(origin, yaw)
        placed |= np.hypot(cells_xy[..., 0] - origin[0], cells_xy[..., 1] - origin[1]) < max(radius, 0.5) + 0.1
    return dict(b.categories)


def camera_poses(env: Any, rng: np.random.Generator, n: int, placed: dict[int, str] | None = None) -> list[np.ndarray]:
    """``n`` random robot-height camera poses on the env's free floor (a third at the map's height and pitch)."""
    from scipy import ndimage

    grid = env.grid
    blocked = grid.blocked(0.3)
    if placed:
        import pybullet as p

        rows, cols = np.indices(grid.shape)
        xy = grid.cell_to_world(np.stack([rows.ravel(), cols.ravel()], axis=1)).reshape(*grid.shape, 2)
        for body in placed:
            lo, hi = p.getAABB(body, physicsClientId=env.world.cid)
            if hi[2] < 0.05:  # rugs
                continue
            blocked |= (xy[..., 0] >= lo[0] - 0.3) & (xy[..., 0] <= hi[0] + 0.3) & (xy[..., 1] >= lo[1] - 0.3) & (
                xy[..., 1] <= hi[1] + 0.3)
    free = ndimage.binary_erosion(~blocked, iterations=1)
    rr, cc = np.nonzero(free)
    if not len(rr):
        raise PerceptionDataError(f"scene '{env.layout.name}' has no free floor for the camera")
    out = []
    for _ in range(int(n)):
        i = int(rng.integers(len(rr)))
        x, y = grid.cell_to_world((rr[i], cc[i]))
        if rng.random() < 1 / 3:
            height, pitch = MAP_CAMERA_HEIGHT, MAP_PITCH_DEG
        else:
            height, pitch = float(rng.uniform(0.8, 1.2)), float(rng.uniform(15.0, 45.0))
        out.append(camera_pose(np.array([x, y, height]), float(rng.uniform(-math.pi, math.pi)), math.radians(pitch)))
    return out


def render_frames(
    tasks: Sequence[str] | None = None,
    split: str = "train",
    seeds: Sequence[int] = (0,),
    frames_per_episode: int = 16,
    seed: int = 0,
    recolor: float = 0.5,
    extra_furniture: int = 0,
    camera: PinholeCamera | None = None,
    vocabulary: Vocabulary | None = None,
    allow_unseen: bool = False,
    withheld: Sequence[str] = (),
) -> FrameSet:
    """Frames of OVMM episodes of ``tasks`` (default: the seen tasks A-H), labelled with generic names.

    Pixels of a ``withheld`` category are labelled -1 (ignored), and the extra furniture builds none.
    """
    from lovmm.sim.household_env import OvmmEnv
    from lovmm.task_table import BY_NAME

    tasks = list(tasks) if tasks is not None else list(seen_tasks())
    for t in tasks:
        if t not in BY_NAME:
            raise PerceptionDataError(f"unknown OVMM task '{t}'; the seen ones are {', '.join(seen_tasks())}")
        spec = BY_NAME[t]
        if not spec.seen and not allow_unseen:
            raise PerceptionDataError(
                f"the pixel embedder trains on the seen scenes only (tasks A-H); '{t}' is task {spec.letter} "
                f"in the unseen scene {spec.scene}"
            )
    if frames_per_episode < 1 or not len(seeds):
        raise PerceptionDataError(f"need at least one seed and one frame per episode, got {len(seeds)} seeds and "
                                  f"{frames_per_episode} frames")
    if not 0.0 <= recolor <= 1.0:
        raise PerceptionDataError(f"recolor is a probability in [0, 1], got {recolor}")
    camera = camera or PinholeCamera()
    vocab = vocabulary or load_vocabulary()
    names = vocab.names
    withheld = check_withheld(withheld, vocab)
    index = {n: i for i, n in enumerate(names)}
    for w in withheld:  # never supervised: ignored like a pixel that shows nothing
        index[w] = -1
    other = index[vocab.other]
    rgbs, depths, poses_, labels, scenes = [], [], [], [], []
    for task in tasks:
        for s in seeds:
            rng = np.random.default_rng([int(seed), zlib.crc32(f"{task}|{split}".encode()), int(s)])
            with OvmmEnv(task, split, int(s)) as env:
                env.reset()
                with env.robot_hidden():
                    cats = {uid: vocab.generic_label(c) for uid, c in env.layout.categories.items()}
                    cats.update({uid: vocab.object_label(o.kind) for uid, o in env.world.objects.items()})
                    extra = add_furniture(env, rng, extra_furniture, withheld) if extra_furniture else {}
                    cats.update({uid: vocab.generic_label(c) for uid, c in extra.items()})
                    if recolor > 0:
                        import pybullet as p

                        for uid in list(env.layout.categories) + list(extra):
                            if rng.random() < recolor:
                                p.changeVisualShape(uid, -1, rgbaColor=_random_rgba(rng), physicsClientId=env.world.cid)
                    lut = np.full(max(cats) + 2, other, dtype=np.int16)
                    for uid, name in cats.items():
                        lut[uid] = index.get(name, other)
                    candidates = camera_poses(env, rng, MAX_TRIES * frames_per_episode, extra)
                    for k in range(frames_per_episode):
                        for pose in candidates[k * MAX_TRIES:(k + 1) * MAX_TRIES]:
                            fr = render_frame(env.world.cid, pose, camera)
                            if np.mean(fr.depth >= MIN_VIEW_DEPTH) >= 0.5:  # not a close-up of a wall
                                break
                        seg = fr.segmentation
                        lab = np.where(seg >= 0, lut[np.clip(seg, 0, len(lut) - 1)], -1).astype(np.int16)
                        lab[~np.isfinite(fr.depth)] = -1
                        rgbs.append(fr.rgb)
                        depths.append(fr.depth)
                        poses_.append(fr.pose)
                        labels.append(lab)
                        scenes.append(env.layout.name)
    return FrameSet(np.stack(rgbs), np.stack(depths).astype(np.float32), np.stack(poses_), np.stack(labels), names,
                    camera, scenes, withheld)


class FrameDataset(Dataset):
    """(inputs, labels) pairs of a ``FrameSet``; ``augment`` adds photometric noise and flips."""

    def __init__(self, frames: FrameSet, augment: bool = False, seed: int = 0) -> None:
        self.frames, self.augment, self.seed = frames, augment, int(seed)
        self._epoch_rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        x = self.frames.inputs(i)
        y = reduce_labels(self.frames.labels[i]).astype(np.int64)
        if self.augment:
            rng = np.random.default_rng([self.seed, i, int(self._epoch_rng.integers(1 << 31))])
            rgb = x[:3] * RGB_STD + RGB_MEAN  # back to [0, 1]
            rgb = rgb * rng.uniform(0.7, 1.3) * rng.uniform(0.85, 1.15, (3, 1, 1))  # brightness, colour balance
            rgb = (rgb - rgb.mean()) * rng.uniform(0.7, 1.3) + rgb.mean()  # contrast
            if rng.random() < 0.5:  # blotchy shading, as on patchwork and tiles
                h, w = rgb.shape[1:]
                k = int(rng.choice([4, 8, 16]))
                blocks = rng.uniform(-0.15, 0.15, (1, -(-h // k), -(-w // k)))
                rgb = rgb + np.repeat(np.repeat(blocks, k, axis=1), k, axis=2)[:, :h, :w]
            rgb = rgb + rng.normal(0.0, 0.02, rgb.shape)
            x[:3] = (np.clip(rgb, 0.0, 1.0) - RGB_MEAN) / RGB_STD
            if rng.random() < 0.5:
                x, y = x[:, :, ::-1].copy(), y[:, ::-1].copy()
        return torch.from_numpy(np.ascontiguousarray(x)), torch.from_numpy(np.ascontiguousarray(y))


class SeenFramesDataModule(L.LightningDataModule):
    """Train/val frames of the seen tasks A-H (see the module docstring), rendered on ``setup``."""

    def __init__(
        self,
        tasks: list[str] | None = None,
        train_seeds: int = 12,
        val_seeds: int = 2,
        frames_per_episode: int = 24,
        batch_size: int = 16,
        seed: int = 0,
        recolor: float = 0.5,
        extra_furniture: int = 0,
        augment: bool = True,
        num_workers: int = 0,
        vocabulary: str | None = None,
        withheld: list[str] | None = None,
    ) -> None:
        super().__init__()
        if train_seeds < 1 or val_seeds < 0 or batch_size < 1:
            raise PerceptionDataError(
                f"need train_seeds >= 1, val_seeds >= 0 and batch_size >= 1, got {train_seeds}, {val_seeds}, {batch_size}"
            )
        self.save_hyperparameters()
        self.tasks = list(tasks) if tasks is not None else list(seen_tasks())
        self.vocabulary = load_vocabulary(vocabulary)
        self.withheld = check_withheld(withheld or (), self.vocabulary)
        self.train_frames: FrameSet | None = None
        self.val_frames: FrameSet | None = None

    def _render(self, split: str, n_seeds: int) -> FrameSet:
        hp = self.hparams
        return render_frames(self.tasks, split, range(n_seeds), hp.frames_per_episode, hp.seed, hp.recolor,
                             hp.extra_furniture, vocabulary=self.vocabulary, withheld=self.withheld)

    def setup(self, stage: str | None = None) -> None:
        """Render the frames (once per process)."""
        if self.train_frames is None:
            self.train_frames = self._render("train", self.hparams.train_seeds)
            log.info("pixel-embedder frames: %d train frames of %s", len(self.train_frames), sorted(set(self.train_frames.scenes)))
        if self.val_frames is None and self.hparams.val_seeds:
            self.val_frames = self._render("val", self.hparams.val_seeds)

    @property
    def label_names(self) -> list[str]:
        """The label of every class index (the vocabulary's names)."""
        return self.vocabulary.names

    @property
    def label_counts(self) -> np.ndarray:
        """Pixel count of every label in the train frames (labels never seen get no loss)."""
        if self.train_frames is None:
            self.setup("fit")
        return self.train_frames.label_counts()

    def train_dataloader(self) -> DataLoader:
        ds = FrameDataset(self.train_frames, augment=self.hparams.augment, seed=self.hparams.seed)
        return DataLoader(ds, batch_size=self.hparams.batch_size, shuffle=True, num_workers=self.hparams.num_workers,
                          drop_last=len(ds) > self.hparams.batch_size)

    def val_dataloader(self) -> DataLoader:
        frames = self.val_frames if self.val_frames is not None else self.train_frames
        return DataLoader(FrameDataset(frames), batch_size=self.hparams.batch_size, num_workers=self.hparams.num_workers)
