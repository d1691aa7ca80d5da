"""``lovmm checkpoints``: look after the checkpoints ``lovmm fit`` runs wrote.

``lovmm checkpoints slim PATH...`` rewrites checkpoints saved before ``lovmm fit`` left out the
installed frozen text encoder (97 MB each for the tiny config instead of about 6 MB) the way it
saves them now: the frozen part's weights are dropped only when they are exactly the installed
package's, and loading puts them back after checking the sha256
(:func:`lovmm.models.checkpoints.restore_frozen`). A PATH is a ``.ckpt`` file or a folder searched
for them (links such as a selection's ``best.ckpt`` are followed to the run, not rewritten).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _checkpoints(paths: list[str]) -> list[Path]:
    found: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            found += sorted(q for q in p.rglob("*.ckpt") if q.is_file() and not q.is_symlink())
        elif p.is_file() and not p.is_symlink():
            found.append(p)
        elif p.is_symlink() and p.resolve().is_file():
            found.append(p.resolve())
        else:
            raise FileNotFoundError(f"{p} is neither a .ckpt file nor a folder; give checkpoints or run folders")
    out: list[Path] = []
    seen: set[Path] = set()
    for p in found:
        if p.resolve() not in seen:
            seen.add(p.resolve())
            out.append(p)
    return out


def _mb(n: int) -> str:
    return f"{n / 1e6:,.1f} MB"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lovmm checkpoints", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="action", required=True)
    slim = sub.add_parser("slim", help="leave the installed frozen text encoder out of older checkpoints")
    slim.add_argument("paths", nargs="+", help=".ckpt files or folders to search for them")
    slim.add_argument("--dry-run", action="store_true", help="list the checkpoints and their sizes; rewrite none")
    slim.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)

    from tqdm import tqdm

    from lovmm.models.checkpoints import CheckpointMismatchError
    from lovmm.models.loading import slim_checkpoint

    files = _checkpoints(args.paths)
    if not files:
        print(f"lovmm checkpoints: no .ckpt files under {', '.join(args.paths)}", file=sys.stderr)
        return 2
    if args.dry_run:
        total = sum(p.stat().st_size for p in files)
        print(f"{len(files)} checkpoint(s), {_mb(total)}; rerun without --dry-run to slim them")
        return 0
    before = after = slimmed = 0
    failed: list[str] = []
    for p in tqdm(files, desc="slim", unit="ckpt", disable=args.no_progress, file=sys.stderr):
        try:
            b, a, parts = slim_checkpoint(p)
        except CheckpointMismatchError as exc:
            failed.append(str(exc))
            continue
        before, after = before + b, after + a
        slimmed += bool(parts)
    print(
        f"{slimmed} of {len(files)} checkpoint(s) slimmed: {_mb(before)} -> {_mb(after)} "
        f"(the rest had nothing installed to leave out)"
    )
    for line in failed:
        print(f"lovmm checkpoints: skipped: {line}", file=sys.stderr)
    return 1 if failed else 0
