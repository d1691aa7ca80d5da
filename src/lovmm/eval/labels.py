"""Honest labels: which parts of an episode were the simulator's oracle or ground truth.

Every episode record (``lovmm eval``), every ``run.json`` (``lovmm eval``, ``lovmm run``) and
every table caption carries ``labels``, a dict with six keys:

- ``observation``: the frame the observation was rendered in. ``robot`` = the robot's own view
  (the calibrated area in front of wherever it stopped, paper §3.1); ``workspace-gt`` = the
  ground-truth frame of the workspace it faces, wherever it stopped (an oracle option);
- ``embedder``: the map's pixel embedder as given (``NAME`` or ``NAME:CHECKPOINT``);
  ``semantic`` is the simulator's ground-truth segmentation. ``none`` when no map was used;
- ``navigation``: ``map`` (localised on the vision-language map, planned on its obstacle grid),
  ``fnr`` (fixed routes: the scene's ground-truth standing poses, in the task's order), ``gt``
  (ground-truth standing poses, ``lovmm run --nav gt``) or ``none`` (tabletop: the robot is
  placed at the workspace's canonical standing pose);
- ``manipulation``: ``checkpoint`` (a trained model; the path is the record's ``checkpoint``),
  ``untrained`` (a randomly initialised model) or ``oracle`` (the simulator's expert);
- ``rooms``: where the map's rooms came from: ``map`` (segmented from the map's own occupancy and
  named by its embedder), ``floor-plan`` (the scene's annotation: an oracle option; maps built
  before rooms were segmented carry it) or ``none`` (no map);
- ``episode_end``: ``benchmark``: the episode ends when the benchmark's success check says its
  goals are met or its step budget is spent (CLIPort's convention); the agent stops on that signal
  and never reads the TSR. Ground truth, and labelled as such.

``GROUND_TRUTH`` says which values are oracle or ground truth; ``caption_line`` writes the
labels of a table's rows as one sentence.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from lovmm.protocol import VIEWS

LABEL_KEYS = ("observation", "embedder", "navigation", "manipulation", "rooms", "episode_end")

# (key, value) -> how a caption says it; values not listed are shown as they are
DESCRIPTIONS: dict[tuple[str, str], str] = {
    ("observation", "robot"): "the robot's own view (from where it stopped)",
    ("observation", "workspace-gt"): "the workspace's ground-truth frame (oracle)",
    ("embedder", "semantic"): "semantic (ground-truth segmentation)",
    ("embedder", "none"): "none (no map)",
    ("navigation", "map"): "the vision-language map",
    ("navigation", "fnr"): "fixed routes (ground-truth standing poses)",
    ("navigation", "gt"): "ground-truth standing poses",
    ("navigation", "none"): "none (placed at the workspace's standing pose)",
    ("manipulation", "checkpoint"): "model checkpoint",
    ("manipulation", "untrained"): "untrained model",
    ("manipulation", "oracle"): "the simulator's oracle (ground truth)",
    ("rooms", "map"): "segmented and named on the map",
    ("rooms", "floor-plan"): "the scene's floor plan (oracle)",
    ("rooms", "none"): "none (no map)",
    ("episode_end", "benchmark"): "the benchmark's (its success check and step budget)",
}

# the values that are the simulator's oracle or ground truth
GROUND_TRUTH: set[tuple[str, str]] = {
    ("observation", "workspace-gt"), ("embedder", "semantic"), ("navigation", "fnr"), ("navigation", "gt"),
    ("manipulation", "oracle"), ("rooms", "floor-plan"), ("episode_end", "benchmark"),
}


def embedder_name(spec: Any) -> str:
    """The label of a map embedder spec: its name (``NAME`` or ``NAME:CKPT`` as given; a dict's ``name``)."""
    if spec is None:
        return "none"
    if isinstance(spec, str):
        return spec
    if isinstance(spec, dict):
        name = spec.get("name", "custom")
        ckpt = spec.get("checkpoint") or spec.get("path")
        return f"{name}:{ckpt}" if ckpt else str(name)
    return getattr(spec, "name", None) or type(spec).__name__


def manipulation_label(policy_name: str | None, model: Any) -> str:
    """``oracle`` without a model; otherwise the policy's kind (``checkpoint`` or ``untrained``)."""
    if model is None:
        return "oracle"
    return policy_name if policy_name in ("checkpoint", "untrained") else "checkpoint"


def make_labels(observation: str, embedder: Any, navigation: str, manipulation: str, rooms: str | None = None,
                episode_end: str = "benchmark") -> dict[str, str]:
    """The labels of an episode or run (see the module docstring); ``rooms`` defaults to ``none``
    without a map."""
    on_map = navigation == "map"
    return {"observation": str(observation), "embedder": embedder_name(embedder) if on_map else "none",
            "navigation": str(navigation), "manipulation": str(manipulation),
            "rooms": str(rooms or "floor-plan") if on_map else "none", "episode_end": str(episode_end)}


def rooms_label(grid: Any) -> str | None:
    """Where a map's rooms came from (``grid.meta["rooms_source"]``; a map without it carries the floor plan)."""
    if grid is None:
        return None
    return str(grid.meta.get("rooms_source") or "floor-plan")


def describe(key: str, value: str) -> str:
    """How a caption says one label value."""
    return DESCRIPTIONS.get((key, value), value)


def is_ground_truth(key: str, value: str) -> bool:
    """Whether a label value is the simulator's oracle or ground truth."""
    return (key, value) in GROUND_TRUTH


def caption_line(rows: Iterable[tuple[str, dict[str, Any] | None]]) -> str:
    """One sentence naming, per label, what each row used: ``Labels: observation = ...; ...``.

    ``rows`` are (row label, labels dict or None when the records did not say). A label that
    all rows share is said once; otherwise per row. Ground-truth/oracle values are marked.
    """
    rows = list(rows)
    if not rows:
        return ""
    parts = []
    for key in LABEL_KEYS:
        per_row = []
        for name, labels in rows:
            value = (labels or {}).get(key)
            per_row.append((name, "not recorded" if value is None else describe(key, str(value))))
        values = list(dict.fromkeys(v for _, v in per_row))
        if len(values) == 1:
            parts.append(f"{key} = {values[0]}")
        else:
            parts.append(f"{key} = " + ", ".join(f"{name}: {v}" for name, v in per_row))
    return "Labels (what was oracle or ground truth): " + "; ".join(parts) + "."


def run_labels(records: Iterable[dict[str, Any]]) -> dict[str, Any] | None:
    """The labels the records of one table row share (a value that differs between records is a list)."""
    merged: dict[str, list[str]] = {}
    found = False
    for rec in records:
        labels = rec.get("labels")
        if not isinstance(labels, dict):
            continue
        found = True
        for key in LABEL_KEYS:
            if key in labels:
                merged.setdefault(key, [])
                if labels[key] not in merged[key]:
                    merged[key].append(str(labels[key]))
    if not found:
        return None
    return {k: (v[0] if len(v) == 1 else " / ".join(v)) for k, v in merged.items()}


def add_protocol_arguments(parser: Any) -> None:
    """``--embedder``, ``--extra-step`` / ``--no-extra-step`` and ``--view``: the OVMM protocol options
    of ``lovmm eval`` and ``lovmm run`` (an argparse parser)."""
    parser.add_argument("--embedder", default=None, metavar="NAME[:CKPT]",
                        help="the map's pixel embedder (default: the agent's; 'semantic' is the ground-truth segmentation)")
    parser.add_argument("--extra-step", dest="extra_step", action="store_true", default=True,
                        help="the paper's additional pick-and-place step after each cross-workspace place (default: on)")
    parser.add_argument("--no-extra-step", dest="extra_step", action="store_false", help="leave the extra step out")
    parser.add_argument("--view", default=None, choices=VIEWS,
                        help="observation frame: robot (the robot's own view, default) or workspace-gt (oracle)")
