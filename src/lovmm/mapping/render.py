"""Drawing a grid map (colour layer, obstacles, a query's region and standing pose, a path)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from lovmm.core.grid import GridMap
from lovmm.mapping.query import QueryResult


def map_image(grid: GridMap, query: QueryResult | None = None) -> np.ndarray:
    """(rows, cols, 3) float RGB: top-down colour, obstacles darkened, unobserved grey, query mask tinted."""
    img = grid.color.astype(np.float32) / 255.0
    unknown = ~grid.observed_mask
    img[unknown] = 0.35
    img[grid.obstacle] *= 0.6
    if query is not None:
        tint = np.array([1.0, 0.1, 0.1])
        img[query.mask] = 0.45 * img[query.mask] + 0.55 * tint
    return img


def _save_png(fig: object, out: Path) -> Path:
    """Write a matplotlib figure to ``out`` atomically and close it."""
    import matplotlib.pyplot as plt

    fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.stem}.", suffix=".png")
    os.close(fd)
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, out)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return out


def save_map_png(
    grid: GridMap,
    out: str | os.PathLike,
    query: QueryResult | None = None,
    path_xy: Sequence[Sequence[float]] | None = None,
    title: str | None = None,
) -> Path:
    """Write the map (and optionally a query's region, standing pose and a driven path) as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    x0, x1, y0, y1 = grid.extent()
    # x is drawn upward, y to the right (the map's rows are x)
    fig, ax = plt.subplots(figsize=(6, 6 * (x1 - x0) / max(y1 - y0, 1e-6) * 0.9 + 0.6), dpi=100)
    ax.imshow(map_image(grid, query), origin="lower", extent=(y0, y1, x0, x1), interpolation="nearest")
    if query is not None:
        sx, sy, yaw = (float(v) for v in query.standing_xy_yaw)
        ax.plot([sy], [sx], "o", color="yellow", markeredgecolor="black", markersize=9, label="standing pose")
        ax.arrow(sy, sx, 0.3 * np.sin(yaw), 0.3 * np.cos(yaw), width=0.02, color="yellow", length_includes_head=True)
        ax.plot([query.center[1]], [query.center[0]], "x", color="white", markersize=10, mew=2, label="region centre")
        from lovmm.geometry import WORKSPACE_SIZE, rect_corners, view_frame

        # the robot's calibrated 1.0 x 0.5 m view from there, as a closed outline
        corners = rect_corners(*view_frame((sx, sy, yaw)), WORKSPACE_SIZE[0] / 2, WORKSPACE_SIZE[1] / 2)
        corners = np.vstack([corners, corners[:1]])
        ax.plot(corners[:, 1], corners[:, 0], "--", color="yellow", lw=1.2,
                label="robot's view" + (" (aimed)" if query.aimed else " (best cell)"))
        ax.legend(loc="upper right", fontsize=7)
    if path_xy is not None and len(path_xy):
        pts = np.asarray(path_xy, dtype=np.float64)
        ax.plot(pts[:, 1], pts[:, 0], "-", color="cyan", lw=2)
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m)")
    scene = grid.meta.get("scene") or "map"
    label = title or (f"{scene}: '{query.phrase}' (score {query.score:.2f})" if query else f"{scene}")
    ax.set_title(label, fontsize=9)
    fig.tight_layout()
    return _save_png(fig, out)


def save_labels_png(grid: GridMap, out: str | os.PathLike, labels: Sequence[str] | None = None) -> Path:
    """Write the map's per-cell argmax over ``labels`` (default: the vocabulary) as a PNG with a legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from lovmm.mapping.query import _Scorer, embedder_from_map
    from lovmm.mapping.vocabulary import load_vocabulary

    labels = list(labels or load_vocabulary().names)
    label_map, _ = _Scorer(grid, embedder_from_map(grid), 0.05).label_map(labels)
    present = [i for i in range(len(labels)) if (label_map == i).any()]
    cmap = plt.get_cmap("tab20", max(len(present), 1))
    img = np.full((*grid.shape, 3), 0.35)
    for k, i in enumerate(present):
        img[label_map == i] = cmap(k)[:3]
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    x0, x1, y0, y1 = grid.extent()
    fig, ax = plt.subplots(figsize=(7, 6 * (x1 - x0) / max(y1 - y0, 1e-6) * 0.9 + 0.6), dpi=100)
    ax.imshow(img, origin="lower", extent=(y0, y1, x0, x1), interpolation="nearest")
    handles = [plt.Rectangle((0, 0), 1, 1, color=cmap(k)[:3]) for k in range(len(present))]
    ax.legend(handles, [labels[i] for i in present], loc="center left", bbox_to_anchor=(1.0, 0.5), fontsize=7)
    ax.set_xlabel("y (m)")
    ax.set_ylabel("x (m)")
    ax.set_title(f"{grid.meta.get('scene') or 'map'}: argmax over the vocabulary ({grid.meta.get('embedder', {}).get('name')})",
                 fontsize=9)
    fig.tight_layout()
    return _save_png(fig, out)
