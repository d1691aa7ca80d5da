"""``lovmm plugins``: every plugin kind and its registered names."""

from __future__ import annotations

import argparse
import json

from lovmm.registry import REGISTRIES


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="lovmm plugins", description=__doc__)
    ap.add_argument("kind", nargs="?", help="only this kind (" + ", ".join(REGISTRIES) + ")")
    ap.add_argument("--json", action="store_true", help="print JSON {kind: [names]}")
    args = ap.parse_args(argv)
    if args.kind and args.kind not in REGISTRIES:
        ap.error(f"unknown plugin kind '{args.kind}'; known kinds: {', '.join(REGISTRIES)}")
    kinds = [args.kind] if args.kind else list(REGISTRIES)
    table = {k: REGISTRIES[k].names() for k in kinds}
    if args.json:
        print(json.dumps(table, indent=2))
        return 0
    width = max((len(n) for names in table.values() for n in names), default=0)
    for kind, names in table.items():
        print(f"{kind} ({len(names)}):")
        for n in names:
            obj = REGISTRIES[kind].get(n)
            doc = (obj.__doc__ or "").strip().splitlines()
            print(f"  {n:<{width}}  {doc[0] if doc else ''}")
    return 0
