"""Pictures: TSR against the number of demonstrations (the paper's Fig. 5), affordance maps, episode
strips (``lovmm eval``'s figures and ``lovmm run``'s ``strip.png`` and ``map.png``).

Every marker of a model's pick or place is drawn at the model's own pixel (``act()``'s ``pick_px`` /
``place_px``, kept in the agent's frames); only an oracle, which acts in poses, has its pose drawn at
the pose's pixel (:func:`action_pixel`). Figures draw with matplotlib's Agg backend; everything is
written atomically.
"""

from __future__ import annotations

import io
import math
import textwrap
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lovmm.core.atomic import atomic_write_bytes
from lovmm.core.observation import Observation


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: str | Path, dpi: int = 110) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    _plt().close(fig)
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def spread_labels(values: Sequence[float], gap: float, lo: float, hi: float) -> list[float]:
    """Label heights for sorted ``values``: each at least ``gap`` above the one before, kept in
    [``lo``, ``hi``] (pushed down from ``hi`` when the stack would run over), as near their values as that allows."""
    out: list[float] = []
    for v in values:
        out.append(max(min(max(v, lo), hi), out[-1] + gap) if out else min(max(v, lo), hi))
    for i in range(len(out) - 1, -1, -1):
        top = hi if i == len(out) - 1 else out[i + 1] - gap
        out[i] = min(out[i], top)
    return out


def plot_tsr_against_n(
    series: dict[str, list[tuple[int, float, float, float]]], out: str | Path, title: str | None = None,
    reference: dict[int, float] | None = None,
) -> Path:
    """Fig. 5 with intervals: per method, mean TSR (%) against demos per task with its 95 % interval
    (``series``: label -> [(n, mean, low, high)]); ``reference``: the paper's LOVMM means by n, dashed."""
    if not any(series.values()):
        raise ValueError("no method has a mean TSR at any n to plot")
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    values: dict[int, list[tuple[float, Any]]] = {}
    for label in sorted(series):
        pts = sorted(series[label])
        if not pts:
            continue
        ns, ms = [p[0] for p in pts], [p[1] for p in pts]
        err = [[p[1] - p[2] for p in pts], [p[3] - p[1] for p in pts]]
        line = ax.errorbar(ns, ms, yerr=err, marker="o", capsize=3, label=label)
        for x, y in zip(ns, ms):
            values.setdefault(x, []).append((y, line[0].get_color()))
    # each n's value labels, in their line's colour, spread apart so close means stay readable
    for x, ys in values.items():
        ys.sort(key=lambda v: v[0])
        for (y, colour), at in zip(ys, spread_labels([v[0] for v in ys], gap=4.5, lo=1.0, hi=99.0)):
            ax.annotate(
                f"{y:.1f}", (x, y), xytext=(x * 1.12, at), textcoords="data", fontsize=7, color=colour, va="center",
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85},
                arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.5} if abs(at - y) > 1.0 else None,
            )
    if reference:
        ref = sorted(reference.items())
        ax.plot([r[0] for r in ref], [r[1] for r in ref], "k--", lw=1, label="LOVMM (paper)")
    ax.set_xscale("log")
    ns = sorted({p[0] for pts in series.values() for p in pts} | set(reference or {}))
    ax.set_xticks(ns)
    ax.set_xticklabels([str(n) for n in ns])
    ax.set_xlim(ns[0] / 1.4, ns[-1] * 1.8)  # room for the value labels right of the last n
    ax.set_xlabel("demonstrations per task (n)")
    ax.set_ylabel("mean TSR over seen tasks (%)")
    ax.set_ylim(0, 100)
    ax.set_title(title or "TSR against demonstrations (95 % interval: seeds x episodes)", fontsize=9)
    ax.grid(alpha=0.3)
    # below the axes, so a long method label never covers a point
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=1, frameon=False)
    return _save(fig, out)


def _yaw_of(pose: np.ndarray) -> float:
    from lovmm.geometry import euler_from_quat

    return float(euler_from_quat(np.asarray(pose)[3:])[2])


def _draw_pose(ax: Any, px: Sequence[int] | None, yaw: float, color: str, label: str) -> None:
    """A dot at (row, col) with an arrow for the tool's yaw (x = rows down the image, y = cols right)."""
    if px is None:
        return
    r, c = float(px[0]), float(px[1])
    length = 18.0
    # the image shows +x (rows) downwards and +y (cols) to the right
    dr, dc = length * math.cos(yaw), length * math.sin(yaw)
    ax.plot([c], [r], marker="o", color=color, markersize=6, markeredgecolor="white")
    ax.annotate("", xy=(c + dc, r + dr), xytext=(c, r), arrowprops={"arrowstyle": "->", "color": color, "lw": 1.6})
    ax.text(c + 4, r - 6, label, color=color, fontsize=7, weight="bold")


def action_pixel(action: dict[str, Any], key: str, pose_key: str, obs: Observation | None) -> list[int] | None:
    """The pixel to draw: the model's own (``action[key]``), else the pose's pixel on ``obs`` (an oracle's)."""
    if action.get(key) is not None:
        return [int(v) for v in np.asarray(action[key]).reshape(-1)[:2]]
    if obs is not None and action.get(pose_key) is not None:
        from lovmm.geometry import xyz_to_pixel

        return list(xyz_to_pixel(np.asarray(action[pose_key])[:3], obs.bounds))
    return None


def _overlay(ax: Any, heat: np.ndarray, shape: tuple[int, int], **kw: Any) -> None:
    """A heatmap stretched over an image of ``shape`` (models may run at a lower resolution)."""
    h, w = shape
    ax.imshow(np.asarray(heat), extent=(-0.5, w - 0.5, h - 0.5, -0.5), **kw)


def plot_affordance(
    pick_obs: Observation,
    place_obs: Observation | None,
    action: dict[str, Any],
    out: str | Path,
    lang: str = "",
    n_rotations_shown: int = 6,
) -> Path:
    """Pick heatmap, place heatmaps over rotations and the chosen SE(3) poses drawn on the observations."""
    plt = _plt()
    place_obs = place_obs if place_obs is not None else pick_obs
    pick_hm = action.get("pick_heatmap")
    place_hm = action.get("place_heatmap")
    pick_px = action_pixel(action, "pick_px", "pick_pose", pick_obs)
    place_px = action_pixel(action, "place_px", "place_pose", place_obs)
    k = int(place_hm.shape[0]) if place_hm is not None else 0
    chosen_rot = int(action.get("place_rot", 0) or 0)
    shown = sorted({chosen_rot, *np.linspace(0, max(k - 1, 0), num=min(n_rotations_shown, max(k, 1))).astype(int).tolist()}) if k else []
    ncols = 4 + len(shown)
    fig, axes = plt.subplots(1, ncols, figsize=(1.6 * ncols, 3.6))
    axes = np.atleast_1d(axes)
    pick_yaw = _yaw_of(action["pick_pose"]) if action.get("pick_pose") is not None else 0.0
    place_yaw = _yaw_of(action["place_pose"]) if action.get("place_pose") is not None else 0.0
    axes[0].imshow(pick_obs.color)
    _draw_pose(axes[0], pick_px, pick_yaw, "red", "pick")
    axes[0].set_title("pick obs", fontsize=8)
    if pick_hm is not None:
        axes[1].imshow(pick_obs.color)
        _overlay(axes[1], pick_hm, pick_obs.color.shape[:2], cmap="inferno", alpha=0.65)
        _draw_pose(axes[1], pick_px, pick_yaw, "cyan", "")
    axes[1].set_title("Q_pick", fontsize=8)
    axes[2].imshow(place_obs.color)
    _draw_pose(axes[2], place_px, place_yaw, "lime", "place")
    extra = []
    for key, unit, scale in (("roll", "°", 180 / math.pi), ("pitch", "°", 180 / math.pi), ("z", " cm", 100.0)):
        if action.get(key) is not None:
            extra.append(f"{key} {float(action[key]) * scale:.1f}{unit}")
    axes[2].set_title("place obs", fontsize=8)
    axes[2].set_xlabel("\n".join(extra), fontsize=7)
    if place_hm is not None:
        axes[3].imshow(place_obs.color)
        _overlay(axes[3], np.asarray(place_hm).max(axis=0), place_obs.color.shape[:2], cmap="inferno", alpha=0.65)
        _draw_pose(axes[3], place_px, place_yaw, "cyan", "")
    axes[3].set_title("Q_place (max over θ)", fontsize=8)
    vmax = float(np.asarray(place_hm).max()) if place_hm is not None else 1.0
    vmin = float(np.asarray(place_hm).min()) if place_hm is not None else 0.0
    for ax, rot in zip(axes[4:], shown):
        _overlay(ax, np.asarray(place_hm)[rot], place_obs.color.shape[:2], cmap="inferno", vmin=vmin, vmax=vmax)
        deg = 360.0 * rot / k
        ax.set_title(f"θ={deg:.0f}°" + (" *" if rot == chosen_rot else ""), fontsize=8)
    for ax in axes:
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    if lang:
        # above the highest panel title (the θ labels), measured after a draw; the tight bounding box
        # of the saved PNG grows to hold it. The instruction is user text: wrapped, and a '$' is not mathtext.
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        top = max(ax.get_tightbbox(renderer).y1 for ax in axes)
        y = fig.transFigure.inverted().transform((0.0, top + 6.0))[1]
        fig.suptitle(textwrap.fill(" ".join(lang.split()), width=int(12 * 1.6 * ncols)), fontsize=9, y=y,
                     va="bottom", parse_math=False)
    return _save(fig, out)


def plot_episode_strip(
    frames: Any, out: str | Path, title: str = "", max_frames: int = 8, step_kinds: Sequence[str | None] | None = None
) -> Path:
    """One column per step: the pick observation with the chosen pick (red) and, below it for a
    cross-workspace task, the place observation with the chosen place (green). ``step_kinds``: each
    step's record ``kind``; an ``extra`` step (the paper's additional pick and place) is titled so."""
    plt = _plt()
    n = min(len(frames.pick_obs), max_frames)
    if n == 0:
        raise ValueError("an episode strip needs at least one step")
    cross = any(p is not None and p is not q for p, q in zip(frames.place_obs[:n], frames.pick_obs[:n]))
    rows = 2 if cross else 1
    fig, axes = plt.subplots(rows, n, figsize=(1.7 * n + 0.4, 3.8 * rows), squeeze=False)
    for i in range(n):
        pick_obs, place_obs, action = frames.pick_obs[i], frames.place_obs[i], frames.actions[i]
        same = place_obs is None or place_obs is pick_obs
        ax = axes[0, i]
        ax.imshow(pick_obs.color)
        _draw_pose(ax, action_pixel(action, "pick_px", "pick_pose", pick_obs), _yaw_of(action["pick_pose"]), "red", "")
        place_ax, place_img = (ax, pick_obs) if same else (axes[1, i], place_obs)
        if not same:
            place_ax.imshow(place_obs.color)
        place_px = action_pixel(action, "place_px", "place_pose", place_img)
        _draw_pose(place_ax, place_px, _yaw_of(action["place_pose"]), "lime", "")
        ok = frames.results[i] if i < len(frames.results) else None
        kind = step_kinds[i] if step_kinds is not None and i < len(step_kinds) else None
        ax.set_title(f"step {i + 1}" + (" (extra)" if kind == "extra" else "") + ("" if ok is None else (" ✓" if ok else " ✗")),
                     fontsize=8)
        for a in axes[:, i]:
            a.set_xticks([])
            a.set_yticks([])
    if cross:
        axes[0, 0].set_ylabel("pick workspace", fontsize=8)
        axes[1, 0].set_ylabel("place workspace", fontsize=8)
        for i in range(n):
            if frames.place_obs[i] is None or frames.place_obs[i] is frames.pick_obs[i]:
                axes[1, i].axis("off")
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, out)


def _all_na(rows: list, phase: str) -> bool:
    return all(b["share"][phase] is None for _, b in rows)


def plot_phases(phases: dict[str, Any], out: str | Path, max_tables: int = 8) -> Path:
    """Where episodes fail: per table a panel of grouped bars, the share (%) of its episodes that
    got past each phase, one bar per row (method). ``phases`` is ``phases.json``'s content:
    ``{table name: {"title", "rows": {row: lovmm.eval.phases.breakdown + tasks}}}``."""
    from lovmm.eval.phases import PHASES

    plt = _plt()
    tables = list(phases.items())[:max_tables]
    if not tables:
        raise ValueError("a phase breakdown needs at least one table")
    # a panel is as tall as its legend needs (one line per run), at least 2.6 in
    heights = [max(2.6, 0.17 * len(t["rows"]) + 0.6) for _, t in tables]
    fig, axes = plt.subplots(len(tables), 1, figsize=(7.2, sum(heights)), squeeze=False,
                             gridspec_kw={"height_ratios": heights})
    for ax, (_, table) in zip(axes[:, 0], tables):
        rows = list(table["rows"].items())
        width = 0.8 / max(1, len(rows))
        x = np.arange(len(PHASES))
        # many runs side by side: only the success bars get numbers (vertical), so they stay legible
        crowded = len(rows) > 6
        for i, (row, b) in enumerate(rows):
            vals = [np.nan if b["share"][p] is None else 100.0 * b["share"][p] for p in PHASES]
            bars = ax.bar(x - 0.4 + width * (i + 0.5), np.nan_to_num(vals, nan=0.0), width,
                          label=f"{row} ({b['episodes']} ep)")
            for bar, v, phase in zip(bars, vals, PHASES):
                if (crowded and phase != PHASES[-1]) or (np.isnan(v) and (crowded or _all_na(rows, phase))):
                    continue
                text = "n/a" if np.isnan(v) else f"{v:.0f}"
                ax.annotate(text, (bar.get_x() + bar.get_width() / 2, 0 if np.isnan(v) else v),
                            textcoords="offset points", xytext=(0, 2), ha="center", fontsize=6,
                            rotation=90 if crowded else 0, va="bottom")
        for j, phase in enumerate(PHASES):
            if _all_na(rows, phase):  # a phase no run has (navigation on the tabletop): said once
                ax.text(x[j], 3, "n/a", ha="center", fontsize=7, color="0.35")
        ax.set_xticks(x)
        ax.set_xticklabels(PHASES, fontsize=8)
        ax.set_ylim(0, 112)
        ax.set_ylabel("episodes past it (%)", fontsize=8)
        ax.set_title(f"Where episodes fail: {table['title']}", fontsize=9)
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))  # beside the bars, never over them
    fig.tight_layout()
    return _save(fig, out)


# -- lovmm run's pictures ---------------------------------------------------------------------


def _mark(img: np.ndarray, px: Sequence[int], color: tuple[int, int, int], r: int = 6) -> None:
    h, w = img.shape[:2]
    rr, cc = np.ogrid[:h, :w]
    ring = np.abs(np.hypot(rr - px[0], cc - px[1]) - r) <= 1.5
    img[ring] = color
    img[max(px[0] - 1, 0):px[0] + 2, max(px[1] - 1, 0):px[1] + 2] = color


def strip_image(frames: Sequence[Any]) -> np.ndarray:
    """(H, W, 3) uint8: per step (an agent ``StepFrame``) the pick observation with the pick in red and
    the place observation with the place in green, each at the model's own pixel (an oracle's pose's)."""
    if not frames:
        raise ValueError("no manipulation step was taken, so there is no episode strip to draw")
    from lovmm.geometry import in_image

    tiles = []
    for f in frames:
        pick, place = f.pick_obs.color.copy(), f.place_obs.color.copy()
        action = {"pick_px": f.pick_px, "place_px": f.place_px, "pick_pose": f.pick_pose, "place_pose": f.place_pose}
        pp = action_pixel(action, "pick_px", "pick_pose", f.pick_obs)
        lp = action_pixel(action, "place_px", "place_pose", f.place_obs)
        if pp is not None and in_image(pp, pick.shape[:2]):
            _mark(pick, pp, (255, 0, 0))
        if lp is not None and in_image(lp, place.shape[:2]):
            _mark(place, lp, (0, 200, 0))
        sep = np.full((pick.shape[0], 4, 3), 255, dtype=np.uint8)
        tiles += [pick, sep, place, np.zeros((pick.shape[0], 10, 3), dtype=np.uint8)]
    return np.concatenate(tiles[:-1], axis=1)


def write_png(path: str | Path, img: np.ndarray) -> Path:
    """An (H, W, 3) uint8 image as a PNG file, written atomically."""
    import imageio.v2 as imageio

    buf = io.BytesIO()
    imageio.imwrite(buf, img, format="png")
    atomic_write_bytes(path, buf.getvalue())
    return Path(path)


def save_episode_pictures(episode: Any, out: Path, env: Any) -> dict[str, Path]:
    """``strip.png`` (when a step was taken) and ``map.png`` (the map with the driven path) of an agent episode.

    With ``nav="gt"`` the map is the simulator's ground-truth grid (drawn only, never read by the
    agent). A ``strip.png`` left in ``out`` by an earlier run is removed when this episode took no
    step, so the folder never shows another run's strip.
    """
    import os
    import tempfile

    from lovmm.mapping.render import save_map_png

    out.mkdir(parents=True, exist_ok=True)
    written = {}
    strip = out / "strip.png"
    if episode.frames:
        written["strip"] = write_png(strip, strip_image(episode.frames))
    elif strip.exists():
        strip.unlink()
    grid = episode.grid if episode.grid is not None else env.grid
    query = next(iter(episode.queries.values()), None)
    fd, tmp = tempfile.mkstemp(dir=out, prefix=".map.", suffix=".png")
    os.close(fd)
    try:
        save_map_png(grid, tmp, query=query, path_xy=episode.path, title=f"{env.layout.name}: driven path")
        os.replace(tmp, out / "map.png")
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    written["map"] = out / "map.png"
    return written
