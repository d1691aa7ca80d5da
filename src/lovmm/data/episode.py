"""Demonstration episodes on disk and the training sample they turn into.

This module is the contract between the simulator (which writes episodes), the data pipeline
(which reads them) and the model (which consumes samples).

**Episode file** (``<task>/<split>/<seed:06d>.npz``, no pickle, written atomically), for T steps:

============== ================= ====================================================
key            dtype, shape      meaning
============== ================= ====================================================
pick_color     uint8 (T,H,W,3)   top-down colour heightmap of the pick workspace
pick_height    float32 (T,H,W)   height above the pick workspace surface, metres
place_color    uint8 (T,H,W,3)   the same for the place workspace (a copy of the pick
place_height   float32 (T,H,W)   one when both are the same workspace)
pick_bounds    float64 (T,3,2)   workspace-frame bounds of each image (geometry.py)
place_bounds   float64 (T,3,2)
pick_pose      float64 (T,7)     suction pose at pick: position, quaternion (x,y,z,w),
                                 in the pick workspace frame
place_pose     float64 (T,7)     suction pose at release, in the place workspace frame
lang           <U (T,)           the manipulation instruction of each step
meta_json      <U ()             JSON: task, split, seed, tsr, n_steps, ...
============== ================= ====================================================

**Sample** (what a Dataset yields; a DataLoader stacks them into a batch):

============== ================= ====================================================
pick_img       float32 (4,H,W)   RGB in [0, 1] and height in metres
place_img      float32 (4,H,W)
lang           str
pick_px        int64 (2,)        (row, col) of the pick
pick_yaw       float32 ()        yaw of the suction at pick (radians)
place_px       int64 (2,)        (row, col) of the place in the place image
place_yaw      float32 ()        yaw of R_place R_pick^-1 (Euler XYZ), in [0, 2 pi)
place_roll     float32 ()        roll of R_place R_pick^-1 (radians)
place_pitch    float32 ()        pitch of R_place R_pick^-1 (radians)
place_z        float32 ()        height of the place pose above the place surface (m)
task           str
============== ================= ====================================================
"""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from lovmm import geometry
from lovmm.core.atomic import atomic_open
from lovmm.core.observation import Step, observation_to_image
from lovmm.errors import LovmmError

EPISODE_KEYS = (
    "pick_color",
    "pick_height",
    "place_color",
    "place_height",
    "pick_bounds",
    "place_bounds",
    "pick_pose",
    "place_pose",
    "lang",
    "meta_json",
)


class EpisodeFileError(LovmmError, ValueError):
    """A demo file that is missing, truncated, corrupt or of the wrong layout."""


def save_episode(path: str | os.PathLike, steps: list[Step], meta: dict[str, Any]) -> None:
    """Write an episode as a compressed npz, atomically; equal inputs give equal bytes."""
    if not steps:
        raise ValueError("an episode needs at least one step")
    arrays = {
        "pick_color": np.stack([s.pick_obs.color for s in steps]).astype(np.uint8),
        "pick_height": np.stack([s.pick_obs.height for s in steps]).astype(np.float32),
        "place_color": np.stack([s.place_obs.color for s in steps]).astype(np.uint8),
        "place_height": np.stack([s.place_obs.height for s in steps]).astype(np.float32),
        "pick_bounds": np.stack([s.pick_obs.bounds for s in steps]).astype(np.float64),
        "place_bounds": np.stack([s.place_obs.bounds for s in steps]).astype(np.float64),
        "pick_pose": np.stack([s.pick_pose for s in steps]).astype(np.float64),
        "place_pose": np.stack([s.place_pose for s in steps]).astype(np.float64),
        "lang": np.array([s.lang for s in steps], dtype=str),
        "meta_json": np.array(json.dumps({**meta, "n_steps": len(steps)}, sort_keys=True), dtype=str),
    }
    with atomic_open(path) as f:
        np.savez_compressed(f, **arrays)


def load_episode(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Read an episode file; a missing, corrupt or foreign file raises one clear EpisodeFileError."""
    path = Path(path)
    if not path.is_file():
        raise EpisodeFileError(f"demo file {path} does not exist; run `lovmm demos` to generate it")
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in EPISODE_KEYS if k not in z.files]
            if missing:
                raise EpisodeFileError(
                    f"demo file {path} lacks {', '.join(missing)}; it is not a lovmm episode "
                    f"(expected keys: {', '.join(EPISODE_KEYS)})"
                )
            data = {k: z[k] for k in EPISODE_KEYS}
    except EpisodeFileError:
        raise
    except (zipfile.BadZipFile, OSError, ValueError, EOFError) as exc:
        raise EpisodeFileError(
            f"demo file {path} is corrupt or truncated ({type(exc).__name__}: {exc}); "
            "delete it and rerun `lovmm demos` to regenerate it"
        ) from None
    n = len(data["lang"])
    for k in EPISODE_KEYS[:-2]:
        if len(data[k]) != n:
            raise EpisodeFileError(f"demo file {path}: '{k}' has {len(data[k])} steps, 'lang' has {n}")
    return data


def episode_meta(data: dict[str, np.ndarray]) -> dict[str, Any]:
    """The JSON metadata stored in an episode."""
    return json.loads(str(data["meta_json"]))


def step_to_sample(data: dict[str, np.ndarray], t: int, n_rotations: int = 36) -> dict[str, Any]:
    """Turn step ``t`` of a loaded episode into a training sample (see the module docstring)."""
    pick_pose, place_pose = data["pick_pose"][t], data["place_pose"][t]
    pick_b, place_b = data["pick_bounds"][t], data["place_bounds"][t]
    pick_px = geometry.xyz_to_pixel(pick_pose[:3], pick_b)
    place_px = geometry.xyz_to_pixel(place_pose[:3], place_b)
    pick_rpy = geometry.euler_from_quat(pick_pose[3:])
    # The place orientation relative to the pick, R_place R_pick^-1: what a model that picks with the
    # identity orientation outputs as its place (LOVMMModule.act: quat_from_euler(roll, pitch, yaw)).
    # Euler XYZ (extrinsic) puts yaw last, R = Rz(yaw) Ry(pitch) Rx(roll), so the yaw is the heading
    # the transport head's k bins represent and roll, pitch tilt the tool in that heading's frame.
    place_rpy = geometry.relative_rotation(place_pose[3:], pick_pose[3:])
    rel_yaw = float(place_rpy[2]) % (2 * np.pi)
    meta = episode_meta(data)
    return {
        "pick_img": observation_to_image(data["pick_color"][t], data["pick_height"][t]),
        "place_img": observation_to_image(data["place_color"][t], data["place_height"][t]),
        "lang": str(data["lang"][t]),
        "pick_px": np.array(pick_px, dtype=np.int64),
        "pick_yaw": np.float32(pick_rpy[2]),
        "place_px": np.array(place_px, dtype=np.int64),
        "place_yaw": np.float32(rel_yaw),
        "place_roll": np.float32(place_rpy[0]),
        "place_pitch": np.float32(place_rpy[1]),
        "place_z": np.float32(place_pose[2] - place_b[2, 0]),
        "task": str(meta.get("task", "")),
    }
