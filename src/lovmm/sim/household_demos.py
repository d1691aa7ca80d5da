"""Writing OVMM oracle demonstrations to disk, and its command line.

``python -m lovmm.sim.household_demos --task T --split S --n N --out DIR`` writes
``DIR/<task>/<split>/<seed:06d>.npz`` (tabletop format), ``<seed:06d>.json`` (the D_i record) and
``index.json``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from lovmm.registry import RegistryError
from lovmm.sim.env import VALID_SPLITS
from lovmm.sim.household_oracle import generate_ovmm_episode
from lovmm.sim.ovmm_tasks import OvmmError, ovmm_spec
from lovmm.task_table import TASK_TABLE


def write_ovmm_demos(task: str, split: str, n: int, out: str | os.PathLike, progress: bool = False) -> Path:
    """Oracle demos of an OVMM task: ``out/<task>/<split>/<seed:06d>.npz`` (tabletop format) and
    ``<seed:06d>.json`` (the D_i record), plus ``index.json``; returns the index path.

    Seeds are ``lovmm.sim.demos.split_seed(split, i)`` for i = 0, 1, ...; failed oracle episodes
    are skipped until ``n`` demos exist. Episodes already on disk (both files readable) are kept.
    """
    from tqdm import tqdm

    from lovmm.data.episode import EpisodeFileError, atomic_write_json, load_episode, save_episode
    from lovmm.sim.demos import split_seed

    ovmm_spec(task)
    if split not in VALID_SPLITS:
        raise OvmmError(f"unknown split '{split}'; choose one of {', '.join(VALID_SPLITS)}")
    if int(n) < 1:
        raise OvmmError(f"the number of demos must be >= 1; got {n}")
    folder = Path(out) / task / split
    folder.mkdir(parents=True, exist_ok=True)
    entries, failed, i = [], [], 0
    bar = tqdm(total=int(n), desc=f"{task} {split}", disable=not progress)
    while len(entries) < int(n):
        if i > 20 * int(n) + 20:
            raise OvmmError(f"the oracle failed {len(failed)} of {i} episodes of {task}; giving up")
        seed = split_seed(split, i)
        i += 1
        npz, side = folder / f"{seed:06d}.npz", folder / f"{seed:06d}.json"
        record = None
        if npz.is_file() and side.is_file():
            try:
                load_episode(npz)
                record = json.loads(side.read_text())
            except (EpisodeFileError, ValueError):
                record = None
        if record is None:
            result = generate_ovmm_episode(task, split, seed)
            if result is None:
                failed.append(seed)
                continue
            steps, meta = result
            save_episode(npz, steps, meta)
            record = {**meta, "n_steps": len(steps)}
            atomic_write_json(side, record)
        entries.append({"seed": seed, "file": npz.name, "lang": record["lang"], "tsr": record["tsr"],
                        "n_steps": record["n_steps"], "record": side.name, "instruction": record["instruction"]})
        atomic_write_json(folder / "index.json", {"task": task, "split": split, "episodes": entries,
                                                  "failed_seeds": failed})
        bar.update(1)
    bar.close()
    return folder / "index.json"


def main(argv: list[str] | None = None) -> int:
    """``python -m lovmm.sim.household_demos --task T --split S --n N --out DIR``: write OVMM oracle demos."""
    import argparse
    import sys

    ap = argparse.ArgumentParser(prog="python -m lovmm.sim.household_demos", description=write_ovmm_demos.__doc__)
    ap.add_argument("--task", required=True, help="an OVMM task: " + ", ".join(t.name for t in TASK_TABLE))
    ap.add_argument("--split", default="train", choices=VALID_SPLITS)
    ap.add_argument("--n", type=int, default=10)
    ap.add_argument("--out", default="demos")
    args = ap.parse_args(argv)
    try:
        index = write_ovmm_demos(args.task, args.split, args.n, args.out, progress=True)
    except (OvmmError, RegistryError) as exc:
        print(f"lovmm household demos: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.n} demos; index {index}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
