"""Training speed: steps per CPU minute of ``lovmm fit`` on household demos, one torch thread.

    python benchmarks/fit_speed.py --demos runs/quickstart/demos \\
        --configs configs/tiny.yaml+configs/plugins/se3_local_fine.yaml,configs/tiny.yaml+configs/baselines/cliport.yaml

Each config (``+`` joins the files merged for one run) trains ``--steps`` steps from the same seed
on the demo folders' tasks, in its own process, and its steps from step 10 to the end are timed in
CPU and wall seconds. ``--modes`` times the optimiser's two ways of stepping in one sitting
(``in-backward``: Adam per parameter inside the backward pass, the memory-saving way; ``after``:
one fused step after it, what models below ``LOVMMModule.step_in_backward_min_params`` do) and
checks that both give the same weights. ``--n-demos 1,100`` runs each config at each number of
demos per task (the first n of each task's demos), and ``--preload`` reads and reduces every demo
file before the first step, so that the timed steps are the steady state (a run's first epoch
otherwise loads its files as it samples them). Each run also gives its samples per step: an epoch of
few samples (n = 1: 27 over the eight seen tasks) ends in a short batch, so at n = 1 a step holds 6.75
samples on average and steps per CPU minute are not comparable across n without samples per CPU
minute. Prints one JSON document with the CPU model (name, family and model number).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
MODES = {"in-backward": 0, "after": 10**12}  # LOVMMModule.step_in_backward_min_params of each mode


def worker(configs: list[str], demos: str, tasks: list[str], steps: int, min_params: int, weights: str,
           n_demos: int | None = None, preload: bool = False) -> dict[str, Any]:
    """One timed training run in this process."""
    import lightning as L
    import torch

    torch.set_num_threads(1)
    from lovmm.models import modules
    from lovmm.models.cli import run_cli

    modules.LOVMMModule.step_in_backward_min_params = min_params
    clock: dict[str, float] = {}

    class Clock(L.Callback):
        def on_train_start(self, trainer: Any, *args: Any) -> None:
            if preload:  # every demo file read and reduced into the dataset's cache, before step 0
                ds = trainer.datamodule.train_set
                t0 = time.process_time()
                for path in ds.files:
                    ds._episode(path)
                clock.update(preload_cpu_s=time.process_time() - t0, files=len(ds.files))

        def on_train_batch_end(self, trainer: Any, pl_module: Any, outputs: Any, batch: Any, batch_idx: int) -> None:
            if trainer.global_step == 10:
                clock.update(wall0=time.perf_counter(), cpu0=time.process_time(), samples=0)
            elif trainer.global_step > 10:  # a step's samples: an epoch's last batch may be short (n = 1)
                clock["samples"] += _batch_len(batch)
            clock.update(wall1=time.perf_counter(), cpu1=time.process_time(), step=trainer.global_step)

    with tempfile.TemporaryDirectory(prefix="fit-speed-") as tmp:
        argv = ["fit", *[a for c in configs for a in ("--config", c)], "--config", "configs/data/demos_household.yaml",
                f"--data.init_args.root={demos}", "--data.init_args.tasks=[" + ",".join(tasks) + "]",
                "--data.init_args.batch_size=8", f"--trainer.max_steps={steps}", "--trainer.val_check_interval=100000",
                "--trainer.limit_val_batches=0", "--trainer.enable_progress_bar=false", "--trainer.logger=false",
                f"--trainer.default_root_dir={tmp}", f"--checkpoint.dirpath={tmp}/ck", "--seed_everything=0",
                "--data.init_args.seed=0", *([f"--data.init_args.n_demos={n_demos}"] if n_demos else [])]
        cli = run_cli(argv, run=False)
        cli.trainer.callbacks.append(Clock())
        cli.trainer.fit(cli.model, cli.datamodule)
    torch.save({k: v.detach().clone() for k, v in cli.model.state_dict().items()}, weights)
    n = clock["step"] - 10
    cpu_s = clock["cpu1"] - clock["cpu0"]
    return {"steps_timed": n, "steps_per_cpu_min": round(60 * n / cpu_s, 1),
            "samples_per_step": round(clock["samples"] / n, 2), "samples_per_cpu_min": round(60 * clock["samples"] / cpu_s, 1),
            "steps_per_wall_min": round(60 * n / (clock["wall1"] - clock["wall0"]), 1),
            "trained_params_M": round(sum(p.numel() for p in cli.model.parameters() if p.requires_grad) / 1e6, 3),
            **({"preload_cpu_s": round(clock["preload_cpu_s"], 1), "demo_files": clock["files"]} if preload else {})}


def _batch_len(batch: Any) -> int:
    """The number of samples in a collated batch (its first tensor's leading size)."""
    import torch

    if isinstance(batch, torch.Tensor):
        return int(batch.shape[0])
    items = batch.values() if isinstance(batch, dict) else batch if isinstance(batch, (list, tuple)) else []
    return next((n for n in (_batch_len(x) for x in items) if n), 0)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--demos", required=True, help="a demo folder `lovmm demos` wrote (e.g. the quickstart's)")
    ap.add_argument("--tasks", default=None, help="its tasks (default: every task folder in it)")
    ap.add_argument("--configs", default="configs/tiny.yaml+configs/plugins/se3_local_fine.yaml,"
                                         "configs/tiny.yaml+configs/baselines/cliport.yaml")
    ap.add_argument("--steps", type=int, default=110, help="training steps per run (the first 10 are not timed)")
    ap.add_argument("--modes", default="in-backward,after", help="comma list of: " + ", ".join(MODES))
    ap.add_argument("--n-demos", default="", help="comma list of demos per task to run each config at "
                                                  "(default: the config's); e.g. 1,100")
    ap.add_argument("--preload", action="store_true", help="load every demo file before the first step (steady state)")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    demos = Path(args.demos)
    tasks = args.tasks.split(",") if args.tasks else sorted(p.name for p in demos.iterdir() if (p / "train").is_dir()) \
        if demos.is_dir() else []
    if not tasks:
        raise SystemExit(f"fit_speed: no demo tasks under {demos}; `lovmm quickstart` or `lovmm demos` writes some")
    if args.worker:
        spec = json.loads(args.worker)
        print(json.dumps(worker(spec["configs"], str(demos.resolve()), tasks, args.steps, spec["min_params"],
                                spec["weights"], spec.get("n_demos"), args.preload)))
        return 0
    modes = [m for m in args.modes.split(",") if m]
    if any(m not in MODES for m in modes):
        raise SystemExit(f"fit_speed: --modes takes {', '.join(MODES)}, got {args.modes!r}")
    from lovmm.models.precision import cpu_info, cpu_label

    try:
        ns = [int(n) for n in args.n_demos.split(",") if n] or [None]
    except ValueError:
        raise SystemExit(f"fit_speed: --n-demos takes a comma list of integers, got {args.n_demos!r}") from None
    report: dict[str, Any] = {"cpu_model": cpu_info()["model"], "cpu": cpu_label(), "cores": os.cpu_count(), "torch_threads": 1,
                              "demos": str(demos), "tasks": tasks, "steps": args.steps, "preload": args.preload,
                              "runs": {}}
    with tempfile.TemporaryDirectory(prefix="fit-speed-w-") as tmp:
        for config, n in ((c, n) for c in args.configs.split(",") for n in ns):
            row: dict[str, Any] = {}
            for mode in modes:
                weights = str(Path(tmp) / f"{len(report['runs'])}-{mode}.pt")
                spec = {"configs": config.split("+"), "min_params": MODES[mode], "weights": weights, "n_demos": n}
                done = subprocess.run([sys.executable, __file__, "--demos", str(demos), "--tasks", ",".join(tasks),
                                       "--steps", str(args.steps), "--worker", json.dumps(spec),
                                       *(["--preload"] if args.preload else [])],
                                      cwd=REPO, capture_output=True, text=True, check=True)
                row[mode] = json.loads(done.stdout.strip().splitlines()[-1])
            if len(modes) == 2:
                import torch

                a, b = (torch.load(str(Path(tmp) / f"{len(report['runs'])}-{m}.pt"), weights_only=True) for m in modes)
                row["same_weights"] = all(torch.equal(a[k], b[k]) for k in a)
                row["speedup_cpu"] = round(row[modes[1]]["steps_per_cpu_min"] / row[modes[0]]["steps_per_cpu_min"], 2)
            key = config if n is None else f"{config} n={n}"
            repeat = sum(k.split(" #")[0] == key for k in report["runs"])  # a repeated config and n: its own row
            report["runs"][key + (f" #{repeat + 1}" if repeat else "")] = row
    if args.out:
        from lovmm.core.atomic import atomic_write_json

        atomic_write_json(args.out, report)
    print(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
