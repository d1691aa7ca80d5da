"""Building a grid map from RGB-D frames with poses.

``build_map(scene)`` drives a robot-height camera through the scene (a coverage pattern over
free floor, or the camera poses the caller gives), renders colour, depth and segmentation,
back-projects every pixel to the world and accumulates it into the grid with ``MapBuilder``:
a running mean of pixel embeddings per cell, the highest point's colour and height, a floor
layer (points below ``obstacle_min_z``) and an obstacle layer (points between
``obstacle_min_z`` and ``robot_height``).

The map then finds its own rooms (``lovmm.mapping.rooms``: its free space cut at doorways and
narrow passages, each room named by the furniture its cells hold) and stores them in
``meta["rooms"]`` with ``meta["rooms_source"] = "map"``. ``rooms="floor-plan"`` stores the
scene's floor plan instead -- an oracle, ``meta["rooms_source"] = "floor-plan"`` and
``meta["rooms_oracle"] = True`` -- for evaluations that name it; the environment variable
``LOVMM_MAP_ROOMS`` sets the default for callers that do not pass ``rooms``.
"""

from __future__ import annotations

import logging
import math
import os
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
from tqdm import tqdm

from lovmm.core.grid import GridMap
from lovmm.errors import LovmmError
from lovmm.mapping.camera import (
    Frame,
    PinholeCamera,
    backproject,
    coverage_poses,
    coverage_positions,
    render_frame,
)
from lovmm.mapping.embedders import PixelEmbedder, PixelEmbedding, embedder_spec
from lovmm.mapping.rooms import SOURCES, find_rooms, floor_plan_rooms, rooms_meta
from lovmm.mapping.scene import MapScene, as_map_scene
from lovmm.registry import MAP_EMBEDDERS

log = logging.getLogger(__name__)


class MapBuildError(LovmmError, ValueError):
    """Bad map-building parameters, or a scene the camera could not observe."""


class MapBuilder:
    """Accumulates frames into the grid layers; ``finalize()`` gives the ``GridMap``."""

    def __init__(
        self,
        floor_bounds: np.ndarray,
        embedder: PixelEmbedder,
        cell_size: float = 0.05,
        obstacle_min_z: float = 0.1,
        robot_height: float = 1.5,
        max_depth: float = 6.0,
    ) -> None:
        if not cell_size > 0:
            raise MapBuildError(f"cell size must be a positive number of metres, got {cell_size}")
        if not 0 < obstacle_min_z < robot_height:
            raise MapBuildError(f"need 0 < obstacle_min_z < robot_height, got {obstacle_min_z} and {robot_height}")
        bounds = np.asarray(floor_bounds, dtype=np.float64)
        self.origin = bounds[:, 0].copy()
        self.cell_size = float(cell_size)
        self.shape = (
            max(1, math.ceil((bounds[0, 1] - bounds[0, 0]) / cell_size - 1e-9)),
            max(1, math.ceil((bounds[1, 1] - bounds[1, 0]) / cell_size - 1e-9)),
        )
        n = self.shape[0] * self.shape[1]
        self.embedder = embedder
        self.obstacle_min_z = float(obstacle_min_z)
        self.robot_height = float(robot_height)
        self.max_depth = float(max_depth)
        self.count = np.zeros(n, dtype=np.int64)
        self.hist: np.ndarray | None = None  # (n, K) category counts, for codebook embeddings
        self.codebook: np.ndarray | None = None
        self.sums: np.ndarray | None = None  # (n, C) feature sums, for dense embeddings
        self.top_z = np.full(n, -np.inf, dtype=np.float64)
        self.color = np.zeros((n, 3), dtype=np.uint8)
        self.floor_hits = np.zeros(n, dtype=np.int32)
        self.obstacle_hits = np.zeros(n, dtype=np.int32)
        self.n_frames = 0

    def add_frame(self, frame: Frame, embedding: PixelEmbedding | None = None) -> int:
        """Accumulate one frame; returns the number of points that fell inside the grid."""
        if embedding is None:
            embedding = self.embedder.embed(frame)
        pts, flat = backproject(frame, self.max_depth)
        rows = np.floor((pts[:, 0] - self.origin[0]) / self.cell_size).astype(np.int64)
        cols = np.floor((pts[:, 1] - self.origin[1]) / self.cell_size).astype(np.int64)
        inside = (rows >= 0) & (rows < self.shape[0]) & (cols >= 0) & (cols < self.shape[1])
        rows, cols, pts, flat = rows[inside], cols[inside], pts[inside], flat[inside]
        cells = rows * self.shape[1] + cols
        z = pts[:, 2]
        self.n_frames += 1
        if not len(cells):
            return 0
        # geometry layers
        n = self.count.size
        self.floor_hits += np.bincount(cells[z < self.obstacle_min_z], minlength=n).astype(np.int32)
        self.obstacle_hits += np.bincount(
            cells[(z >= self.obstacle_min_z) & (z <= self.robot_height)], minlength=n
        ).astype(np.int32)
        # the highest point of each cell: sort by cell, then height (one argsort of cell + height rank)
        zr = (z - z.min()) / (np.ptp(z) + 1e-9) * 0.999
        order = np.argsort(cells + zr)
        sc = cells[order]
        last = np.r_[sc[1:] != sc[:-1], True]
        top = order[last]
        higher = z[top] > self.top_z[cells[top]]
        upd = top[higher]
        self.top_z[cells[upd]] = z[upd]
        self.color[cells[upd]] = frame.rgb.reshape(-1, 3)[flat[upd]]
        # embeddings: a running mean, kept as sums (or category counts) and counts
        if embedding.codes is not None:
            self._add_codes(cells, embedding.codes.reshape(-1)[flat], embedding.codebook)
        else:
            self._add_dense(cells, flat, embedding.dense, frame.depth.shape)
        return len(cells)

    def _add_codes(self, cells: np.ndarray, codes: np.ndarray, codebook: np.ndarray) -> None:
        keep = codes >= 0
        cells, codes = cells[keep], codes[keep].astype(np.int64)
        if self.hist is None:
            self.codebook = np.asarray(codebook, dtype=np.float32)
            self.hist = np.zeros((self.count.size, len(codebook)), dtype=np.int32)
        elif codebook is not self.codebook and not np.array_equal(codebook, self.codebook):
            raise MapBuildError("the embedder changed its codebook between frames; prepare() once per map")
        k = self.hist.shape[1]
        self.hist += np.bincount(cells * k + codes, minlength=self.hist.size).astype(np.int32).reshape(self.hist.shape)
        self.count += np.bincount(cells, minlength=self.count.size)

    def _add_dense(self, cells: np.ndarray, flat: np.ndarray, dense: np.ndarray, shape: tuple[int, int]) -> None:
        h, w = shape
        fh, fw = dense.shape[:2]
        v, u = np.divmod(flat, w)
        fv = np.minimum((v * fh) // h, fh - 1)
        fu = np.minimum((u * fw) // w, fw - 1)
        feats = dense[fv, fu].astype(np.float32)
        if self.sums is None:
            self.sums = np.zeros((self.count.size, feats.shape[1]), dtype=np.float32)
        order = np.argsort(cells, kind="stable")
        sc = cells[order]
        starts = np.flatnonzero(np.r_[True, sc[1:] != sc[:-1]])
        self.sums[sc[starts]] += np.add.reduceat(feats[order], starts, axis=0)
        self.count[sc[starts]] += np.diff(np.r_[starts, len(sc)])

    def finalize(self, meta: Mapping[str, Any] | None = None) -> GridMap:
        """The map of everything added so far (embeddings as float16 running means)."""
        observed = np.flatnonzero(self.count > 0)
        if self.hist is not None:
            mean = (self.hist[observed].astype(np.float32) @ self.codebook) / self.count[observed, None]
        elif self.sums is not None:
            mean = self.sums[observed] / self.count[observed, None]
        else:
            mean = np.zeros((0, max(self.embedder.dim, 1)), dtype=np.float32)
        height = np.where(np.isfinite(self.top_z), self.top_z, np.nan).astype(np.float32)
        info = {
            "embedder": self.embedder.spec(),
            "embedder_info": self.embedder.info(),
            "n_frames": self.n_frames,
            "obstacle_min_z": self.obstacle_min_z,
            "robot_height": self.robot_height,
        }
        info.update(dict(meta or {}))
        return GridMap(
            origin=self.origin.copy(),
            cell_size=self.cell_size,
            shape=self.shape,
            observed=observed.astype(np.int64),
            embeddings=mean.astype(np.float16),
            obstacle=(self.obstacle_hits > 0).reshape(self.shape),
            floor=(self.floor_hits > 0).reshape(self.shape),
            color=self.color.reshape(*self.shape, 3).copy(),
            height=height.reshape(self.shape),
            meta=info,
        )


def build_map(
    scene: Any,
    cell_size: float = 0.05,
    embedder: str | Mapping[str, Any] | PixelEmbedder = "semantic",
    camera: PinholeCamera | None = None,
    camera_poses: Iterable[np.ndarray] | None = None,
    spacing: float = 1.0,
    n_yaws: int = 8,
    camera_height: float = 1.0,
    pitch_down_deg: float = 30.0,
    robot_height: float = 1.5,
    scene_name: str = "",
    progress: bool = False,
    rooms: str | None = None,
) -> GridMap:
    """Render frames through ``scene`` (a coverage pattern unless ``camera_poses`` is given) into a map.

    ``embedder``: a plugin, its spec, or ``NAME[:WEIGHTS]`` (``lseg-tiny:runs/x.ckpt``); the default
    is the ``semantic`` oracle (ground-truth segmentation); the agent and ``lovmm map build`` use
    ``lovmm.mapping.embedders.DEFAULT_EMBEDDER`` (the learned ``lseg-tiny``).

    ``rooms``: ``"map"`` (the default) finds the rooms from the map itself (``rooms.find_rooms``);
    ``"floor-plan"`` stores the scene's floor plan, labelled as the oracle it is
    (``meta["rooms_source"]``, ``meta["rooms_oracle"]``). None: ``$LOVMM_MAP_ROOMS``, else ``"map"``.
    """
    rooms = rooms or os.environ.get("LOVMM_MAP_ROOMS") or "map"
    if rooms not in SOURCES:
        raise MapBuildError(f"rooms {rooms!r}: choose {' or '.join(SOURCES)} (the scene's floor plan, an oracle)")
    ms: MapScene = as_map_scene(scene)
    camera = camera or PinholeCamera()
    if not isinstance(embedder, PixelEmbedder):
        embedder = MAP_EMBEDDERS.build(embedder_spec(embedder))  # a name, NAME:WEIGHTS or a spec mapping
    embedder.prepare(ms.categories)
    if camera_poses is None:
        positions = coverage_positions(ms.client, ms.floor_bounds, ms.floor_ids, spacing, camera_height=camera_height)
        if not len(positions):
            raise MapBuildError(
                f"no free floor position on a {spacing} m grid inside {ms.floor_bounds.tolist()}; "
                "check floor_bounds and floor_ids, or give camera_poses"
            )
        poses = list(coverage_poses(positions, camera_height, n_yaws, pitch_down_deg))
    else:
        poses = [np.asarray(q, dtype=np.float64) for q in camera_poses]
    if not poses:
        raise MapBuildError("no camera poses to build the map from")
    builder = MapBuilder(ms.floor_bounds, embedder, cell_size=cell_size, robot_height=robot_height)
    link_seg = embedder.needs_link_segmentation
    for pose in tqdm(poses, desc="map frames", disable=not progress, leave=False):
        builder.add_frame(render_frame(ms.client, pose, camera, link_segmentation=link_seg))
    cats = sorted(set(ms.categories.values()))
    grid = builder.finalize(
        {
            "scene": scene_name,
            "categories": cats,
            "workspace_names": list(ms.workspace_names),
            "camera": {"width": camera.width, "height": camera.height, "fov_y_deg": camera.fov_y_deg,
                       "height_m": camera_height, "pitch_down_deg": pitch_down_deg},
            "camera_positions": [[round(float(v), 4) for v in q[:2]] for q in poses[::max(1, n_yaws if camera_poses is None else 1)]],
        }
    )
    found = find_rooms(grid, embedder) if rooms == "map" else floor_plan_rooms(ms.rooms, grid)
    grid.meta.update(rooms_meta(grid, found, rooms))
    return grid
