"""The top-down vision-language grid map and its compact file format.

Cell ``(row, col)`` covers ``x in [x0 + row * cell, x0 + (row + 1) * cell)`` and
``y in [y0 + col * cell, ...)`` in the world frame: rows run along world x and columns along
world y, the same convention as the workspace heightmaps (``lovmm.geometry``).

Layers (all ``(rows, cols)`` unless noted):

- ``embeddings``: float16 ``(n_observed, dim)`` running-mean pixel embedding of every observed
  cell, in the order of ``observed`` (flat cell indices, ascending);
- ``obstacle``: bool, a point between ``obstacle_min_z`` and the robot height fell in the cell;
- ``floor``: bool, a point of the floor (below ``obstacle_min_z``) was seen in the cell;
- ``color``: uint8 ``(rows, cols, 3)`` colour of the highest point seen (the top-down view);
- ``height``: float32 height of the highest point seen (``nan`` where unobserved).

On disk (``save``/``load``) the map is one ``.npz`` with no pickled objects: a JSON ``meta``
string, the observed indices, the float16 embeddings stored as their unique rows plus one code
per observed cell (cells of one category share an embedding, so this is lossless and small),
and the layers. ``load(save(m)) == m`` exactly.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from lovmm.errors import LovmmError

FORMAT_VERSION = 1


class MapFileError(LovmmError, ValueError):
    """A map file that is missing, unreadable or not a lovmm map."""


@dataclass
class GridMap:
    """A top-down vision-language grid map (see the module docstring for the layers)."""

    origin: np.ndarray  # (2,) world (x0, y0) of the corner of cell (0, 0)
    cell_size: float
    shape: tuple[int, int]
    observed: np.ndarray  # (n,) int64 flat indices, ascending
    embeddings: np.ndarray  # (n, dim) float16
    obstacle: np.ndarray  # (rows, cols) bool
    floor: np.ndarray  # (rows, cols) bool
    color: np.ndarray  # (rows, cols, 3) uint8
    height: np.ndarray  # (rows, cols) float32, nan where unobserved
    meta: dict[str, Any] = field(default_factory=dict)
    # (unique rows, code per observed cell) of ``embeddings``, computed once; not part of equality
    _unique: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False, compare=False)

    def unique_embeddings(self) -> tuple[np.ndarray, np.ndarray]:
        """(U, dim) float16 distinct embedding rows and the (n_observed,) row index of every cell.

        Cells of one category share one embedding, so queries score U rows instead of every cell.
        """
        if self._unique is None or len(self._unique[1]) != len(self.embeddings):
            emb = np.ascontiguousarray(self.embeddings, dtype=np.float16)
            bits = emb.view(np.uint16)
            if len(bits):
                rows, codes = np.unique(bits, axis=0, return_inverse=True)
            else:
                rows, codes = bits.reshape(0, emb.shape[1]), np.zeros(0, dtype=np.int64)
            self._unique = (rows.view(np.float16), codes.reshape(-1).astype(np.int64))
        return self._unique

    # -- geometry ---------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Embedding dimension."""
        return int(self.embeddings.shape[1])

    @property
    def observed_mask(self) -> np.ndarray:
        """(rows, cols) bool: cells with at least one point."""
        mask = np.zeros(self.shape[0] * self.shape[1], dtype=bool)
        mask[self.observed] = True
        return mask.reshape(self.shape)

    def world_to_cell(self, xy: np.ndarray | tuple[float, float]) -> tuple[int, int]:
        """World (x, y) to the (row, col) of the cell that contains it (may lie outside the grid)."""
        return (
            math.floor((float(xy[0]) - self.origin[0]) / self.cell_size),
            math.floor((float(xy[1]) - self.origin[1]) / self.cell_size),
        )

    def cell_to_world(self, cell: tuple[int, int] | np.ndarray) -> np.ndarray:
        """(row, col) (or an (n, 2) array of them) to the world (x, y) of the cell centre."""
        cell = np.asarray(cell, dtype=np.float64)
        return self.origin + (cell + 0.5) * self.cell_size

    def in_grid(self, cell: tuple[int, int]) -> bool:
        """Whether a (row, col) lies inside the grid."""
        return 0 <= cell[0] < self.shape[0] and 0 <= cell[1] < self.shape[1]

    def extent(self) -> tuple[float, float, float, float]:
        """(x0, x1, y0, y1) world extent of the grid."""
        x0, y0 = (float(v) for v in self.origin)
        return x0, x0 + self.shape[0] * self.cell_size, y0, y0 + self.shape[1] * self.cell_size

    def dense_embeddings(self, dtype: Any = np.float32) -> np.ndarray:
        """(rows, cols, dim) embeddings with zeros in unobserved cells (large; for inspection)."""
        out = np.zeros((self.shape[0] * self.shape[1], self.dim), dtype=dtype)
        out[self.observed] = self.embeddings
        return out.reshape(*self.shape, self.dim)

    def blocked(self, robot_radius: float = 0.0, unknown_is_blocked: bool = True) -> np.ndarray:
        """(rows, cols) bool planning grid: obstacles inflated by ``robot_radius`` (and unknown cells).

        Unknown cells are those where neither floor nor obstacle was seen; a robot should not
        drive where the map has never looked.
        """
        blocked = self.obstacle.copy()
        if unknown_is_blocked:
            blocked |= ~(self.floor | self.obstacle)
        if robot_radius > 0:
            r = math.ceil(robot_radius / self.cell_size - 1e-9)
            yy, xx = np.mgrid[-r : r + 1, -r : r + 1]
            disk = (yy**2 + xx**2) * self.cell_size**2 <= robot_radius**2 + 1e-12
            blocked = ndimage.binary_dilation(blocked, structure=disk)
        return blocked

    # -- comparison -------------------------------------------------------------------
    def equals(self, other: GridMap) -> bool:
        """Exact equality of every layer and the metadata."""
        return (
            np.array_equal(self.origin, other.origin)
            and self.cell_size == other.cell_size
            and tuple(self.shape) == tuple(other.shape)
            and np.array_equal(self.observed, other.observed)
            and self.embeddings.dtype == other.embeddings.dtype
            and np.array_equal(self.embeddings, other.embeddings)
            and np.array_equal(self.obstacle, other.obstacle)
            and np.array_equal(self.floor, other.floor)
            and np.array_equal(self.color, other.color)
            and np.array_equal(self.height, other.height, equal_nan=True)
            and self.meta == other.meta
        )

    def dense_float32_bytes(self) -> int:
        """Bytes of a dense float32 (rows, cols, dim) grid of the same area and dimension."""
        return int(self.shape[0] * self.shape[1] * self.dim * 4)

    # -- file format ------------------------------------------------------------------
    def save(self, path: str | os.PathLike) -> Path:
        """Write the map to ``path`` (.npz) atomically."""
        path = Path(path)
        if path.suffix != ".npz":
            raise MapFileError(f"map files end in .npz, got '{path}'")
        path.parent.mkdir(parents=True, exist_ok=True)
        # unique rows of the raw float16 bits: lossless, and one row per category for `semantic`
        codebook, codes = self.unique_embeddings()
        code_dtype = np.uint16 if len(codebook) <= np.iinfo(np.uint16).max else np.uint32
        meta = dict(self.meta)
        header = {
            "format": "lovmm-grid-map",
            "version": FORMAT_VERSION,
            "origin": [float(v) for v in self.origin],
            "cell_size": float(self.cell_size),
            "shape": [int(v) for v in self.shape],
            "dim": self.dim,
            "meta": meta,
        }
        arrays = {
            "header": np.array(json.dumps(header, sort_keys=True)),
            "observed": self.observed.astype(np.uint32),
            "codebook": codebook,
            "codes": codes.reshape(-1).astype(code_dtype),
            "obstacle": np.packbits(self.obstacle.reshape(-1)),
            "floor": np.packbits(self.floor.reshape(-1)),
            "color": self.color.astype(np.uint8),
            "height": self.height.astype(np.float32),
        }
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=".npz.tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez_compressed(fh, **arrays)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> GridMap:
        """Read a map written by ``save``."""
        path = Path(path)
        if not path.is_file():
            raise MapFileError(f"map file '{path}' does not exist; build one with `lovmm map build`")
        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                if header.get("format") != "lovmm-grid-map":
                    raise MapFileError(f"'{path}' is not a lovmm grid map (format {header.get('format')!r})")
                shape = tuple(int(v) for v in header["shape"])
                n_cells = shape[0] * shape[1]
                codebook = data["codebook"].astype(np.float16)
                codes = data["codes"].astype(np.int64)
                emb = codebook[codes] if len(codes) else np.zeros((0, int(header["dim"])), np.float16)
                return cls(
                    origin=np.asarray(header["origin"], dtype=np.float64),
                    cell_size=float(header["cell_size"]),
                    shape=shape,  # type: ignore[arg-type]
                    observed=data["observed"].astype(np.int64),
                    embeddings=emb,
                    obstacle=np.unpackbits(data["obstacle"], count=n_cells).astype(bool).reshape(shape),
                    floor=np.unpackbits(data["floor"], count=n_cells).astype(bool).reshape(shape),
                    color=data["color"],
                    height=data["height"],
                    meta=header.get("meta", {}),
                    _unique=(codebook, codes),
                )
        except MapFileError:
            raise
        except (KeyError, ValueError, OSError, json.JSONDecodeError) as exc:
            raise MapFileError(f"cannot read map file '{path}': {exc}") from exc
