"""``lovmm experiment CONFIG``: run one of the paper's experiments from its config, resumably.

    lovmm experiment configs/experiments/table1.yaml --dry-run      # every phase's commands, the time estimate
    lovmm experiment configs/experiments/table1.yaml                # demos, fit, select, test, report
    lovmm experiment configs/experiments/table1.yaml --tiny         # the config's tiny block (minutes; a test)
    lovmm experiment configs/experiments/table3.yaml --set fit.budget_minutes=5
    lovmm experiment configs/experiments/table1.yaml --backend ray  # the same jobs as Ray tasks
    lovmm experiment CONFIG --phase test --shard 3/8               # one SLURM array task of one phase
    lovmm experiment configs/experiments/localisation.yaml          # a study (study: NAME in the config)

Phases: ``demos`` (``lovmm demos``), ``fit`` (``lovmm fit`` under a CPU time budget, checkpoints kept
every ``fit.ckpt_every`` steps, logged to the configured Lightning logger, TensorBoard by default),
``select`` (validation episodes, or the validation loss), ``test`` (``lovmm eval`` of the selected and
the last checkpoints on each set) and ``report`` (``<out>/<name>.json`` and ``.md``, the paper tables
and their phase breakdowns in ``<out>/tables/<set>``). ``--phase review``, run only when asked for:
why each set's episodes failed, with strips (``lovmm eval --review``, into ``<out>/review/<set>``).
Rerun the same command after an interruption: a finished job is never run again; a changed config
makes new runs.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from lovmm.eval.experiment import config as xcfg
from lovmm.eval.experiment import protocol, report
from lovmm.eval.jobs import BACKENDS, JobError, Pool, done_times, shard_of, shown, wall_seconds

PHASES = ("demos", "fit", "select", "test", "report")
EXTRA_PHASES = ("review",)  # run only when asked for (``--phase review``), never by ``all``
# rough seconds per unit on one core of a quiet machine, for the printed estimate only; a household
# episode is the A-P mean of benchmarks/eval_speed.py (learned tiny model, 0.95 s on an AMD EPYC
# f25m1, 2026-12-24, benchmarks/results/eval_speed_all_tasks.json; 1.07 s before that day's changes)
EST_SECONDS = {"household_demo": 3.0, "household_episode": 0.95, "tabletop_episode": 0.7, "fit_start": 20.0}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lovmm experiment", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog="configs: configs/experiments/*.yaml; methods: configs/methods/*.yaml. "
                                       "Arguments after `--` go to every lovmm fit, e.g. -- --trainer.devices=4 "
                                       "--trainer.strategy=ddp (Lightning's DDP)")
    p.add_argument("config", help="experiment YAML, e.g. configs/experiments/table1.yaml")
    p.add_argument("--tiny", action="store_true", help="apply the config's 'tiny' block (every phase at the smallest size)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. fit.budget_minutes=5 or methods.cliport.seeds=[0,1] (repeatable)")
    p.add_argument("--out", default=None, help="output folder (default: the config's 'out')")
    p.add_argument("--phase", default="all", choices=("all", *PHASES, *EXTRA_PHASES),
                   help="run one phase only (default: all = demos to report); 'review': why each set's episodes "
                        "failed, with strips (lovmm eval --review per set, into <out>/review/<set>)")
    p.add_argument("--strips", type=int, default=1, help="with --phase review: failed episodes per row and task to draw")
    p.add_argument("--shard", default=None, metavar="K/N", help="only the jobs i with i %% N == K-1 of each phase run")
    p.add_argument("--backend", default=None, choices=BACKENDS, help="job backend (default: the config's, else local)")
    p.add_argument("--ray-address", default=None, help="a running Ray cluster (default: a local one with --parallel CPUs)")
    p.add_argument("--parallel", type=int, default=None, help="jobs at once (default: the config's, else the CPU cores)")
    p.add_argument("--publish", action="store_true", help="also write <name>.json/.md into benchmarks/results/")
    p.add_argument("--dry-run", action="store_true", help="print every phase's commands and the time estimate; run nothing")
    p.add_argument("--status", action="store_true",
                   help="where a (running or stopped) experiment stands: jobs and episodes done per phase, what runs "
                        "now, a rough time left; runs nothing")
    return p


def status_lines(exp: xcfg.Experiment, parallel: int, now: float | None = None) -> list[str]:
    """``--status``: per phase the jobs done, for selection and test the episodes written (a running
    ``lovmm eval`` writes one file per finished episode), the jobs whose log moved in the last 10
    minutes, and a rough time left from ``EST_SECONDS``."""
    from lovmm.eval.cli import checkpoints_to_select

    now = time.time() if now is None else now
    lines = [f"experiment {exp.name} (out {exp.root}): status at {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(now))}"]
    left_s = 0.0
    phases = {"demos": protocol.demo_jobs(exp), "fit": protocol.fit_jobs(exp),
              "select": protocol.select_jobs(exp), "test": protocol.test_jobs(exp)}
    for phase, jobs in phases.items():
        if not jobs:
            continue
        finished = {j.name: j.finished() for j in jobs}  # (each reads its done marker once)
        todo = [j for j in jobs if not finished[j.name]]
        running = [j.name for j in todo if j.log.is_file() and now - j.log.stat().st_mtime < 600]
        line = f"{phase}: {len(jobs) - len(todo)}/{len(jobs)} job(s) done"
        if phase in ("select", "test"):
            have = want = 0
            for j in jobs:
                times = 1  # a selection job: every checkpoint of the run, each on the same validation episodes
                if phase == "select":
                    times = max(1, len(checkpoints_to_select(Path(j.args[j.args.index("--select") + 1]))))
                got, n = protocol.eval_job_episodes(j, finished[j.name], times)
                have, want = have + got, want + n
                per = EST_SECONDS["tabletop_episode" if "tabletop" in j.name else "household_episode"]
                left_s += (n - got) * per
            line += f"; {have:,}/{want:,} episodes"
        elif phase == "fit":
            left_s += len(todo) * (exp.budget_minutes * 60 + EST_SECONDS["fit_start"])
            cpu_note = _fit_cpus_note([j for j in jobs if finished[j.name]], bool(todo))
        else:
            left_s += len(todo) * (max(exp.demos) + exp.val_demos) * EST_SECONDS["household_demo"]
        spans = done_times([j for j in jobs if finished[j.name]])
        if spans:
            line += (f"; wall {wall_seconds(spans) / 3600:.2f} h while its finished jobs ran "
                     f"(their own {sum(b - a for a, b in spans) / 3600:.2f} h)")
        if running:
            line += f"; running now: {', '.join(running)}"
        lines.append(line)
        if phase == "fit" and cpu_note:
            lines.append(cpu_note)
    lines.append(f"left: about {left_s / max(1, parallel) / 3600:.1f} h with {parallel} job(s) at once "
                 f"(rough: {EST_SECONDS} s per unit, quiet machine; a phase's jobs not yet planned, such as the "
                 "selection of a fit still running, are counted when their inputs exist)")
    return lines


def _fit_cpus_note(done: list[Any], more_to_run: bool) -> str:
    """The CPUs the finished fits ran on (their done markers), and a warning when fits still to run
    would train on another CPU model here: the same CPU minutes buy different steps there."""
    from lovmm.models.precision import cpu_label

    counts: dict[str, int] = {}
    for j in done:
        try:
            cpu = json.loads(j.done.read_text()).get("cpu") or "not recorded"
        except (OSError, ValueError):
            cpu = "not recorded"
        counts[cpu] = counts.get(cpu, 0) + 1
    if not counts:
        return ""
    here = cpu_label()
    note = "  fits trained on: " + "; ".join(f"{cpu} ({k})" for cpu, k in counts.items())
    known = [c for c in counts if c != "not recorded"]
    if more_to_run and known and here not in known:
        note += (f"; this machine is {here}: the fits still to run would get different steps from the same "
                 "CPU minutes (the report's training table names each run's CPU)")
    return note


def review_sets(exp: xcfg.Experiment, strips: int = 1) -> list[Path]:
    """``lovmm eval --review`` of each test set's evaluation folders (a borrowed run's where it lies)
    into ``<out>/review/<set>/``: every failed episode's class per row (method and n) and task, and
    ``strips`` strips per row and task; the review.md files written."""
    import torch

    from lovmm.eval.review import review

    torch.set_num_threads(1)  # the evaluation jobs' --threads 1, so the reruns sum their floats in the same order
    written = []
    for name in exp.sets:
        folders = protocol.evaluated_folders(exp, name)
        if not folders:
            continue
        out = exp.root / "review" / name
        review(folders, out, strips=strips, progress=False,
               command=f"lovmm experiment {exp.name} --phase review (set {name})")
        written.append(out / "review.md")
    return written


def phase_walls(exp: xcfg.Experiment) -> dict[str, dict[str, float]]:
    """Per phase, from the done markers of its finished jobs (every session's runs, interrupted
    attempts left out): ``wall_h``, the hours during which at least one of them ran, ``job_h``,
    their own hours summed, and ``jobs``, how many."""
    out = {}
    for phase, jobs in (("demos", protocol.demo_jobs(exp)), ("fit", protocol.fit_jobs(exp)),
                        ("select", protocol.select_jobs(exp)), ("test", protocol.test_jobs(exp))):
        spans = done_times(jobs)
        if spans:
            out[phase] = {"wall_h": round(wall_seconds(spans) / 3600, 3),
                          "job_h": round(sum(b - a for a, b in spans) / 3600, 3), "jobs": len(spans)}
    return out


def estimate_hours(exp: xcfg.Experiment, cores: int, parallel: int) -> float:
    """A rough wall-time estimate of the whole experiment (hours), from ``EST_SECONDS``."""
    n_runs = len(protocol.runs(exp))
    seen = len(exp.seen)
    demos = seen * (max(exp.demos) + exp.val_demos) * EST_SECONDS["household_demo"] / cores
    train = -(-n_runs // max(1, min(cores, parallel))) * (exp.budget_minutes * 60 + EST_SECONDS["fit_start"])
    n_ckpts = max(1, exp.expected_steps // exp.ckpt_every) + 1
    select = (n_runs * n_ckpts * seen * exp.select_episodes * EST_SECONDS["household_episode"]
              if exp.select_by == "episodes" else 0.0)
    test = 0.0
    for s in exp.sets.values():
        tasks = [t for t in protocol.set_tasks(exp, s.tasks).split(",") if t]
        per = EST_SECONDS["tabletop_episode" if s.tasks.startswith("tabletop") else "household_episode"]
        test += sum(s.episodes_of(m.n) for m in protocol.set_models(exp, s.name)
                    if not protocol.is_borrowed(m)) * len(tasks) * per
    return (demos + train + (select + test) / cores) / 3600


def plan(exp: xcfg.Experiment) -> list[str]:
    """Every command of every phase, as run from scratch."""
    jobs = protocol.demo_jobs(exp) + protocol.fit_jobs(exp, fresh=True) + protocol.select_jobs(exp) + protocol.test_jobs(exp)
    return [shown(j.argv) for j in jobs]


def write_outputs(exp: xcfg.Experiment, rep: dict, publish: bool) -> Path:
    """``<out>/<name>.json/.md``, ``<out>/tables/<set>/`` (the paper-shaped and phase tables of each
    test set's evaluation folders), Fig. 5 for a demo-count grid."""
    from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
    from lovmm.eval.cli import write_tables_and_chart

    out = exp.root
    # per set, every tested model's folder (a borrowed run's in the experiment it came from): one tables
    # folder per set, since two sets may test the same checkpoints on the same episodes (with and
    # without the extra step), which one merged table would hold once
    for name in exp.sets:
        folders = protocol.evaluated_folders(exp, name)
        if folders:
            write_tables_and_chart(folders, out / "tables" / name)
    seen = (rep.get("sets") or {}).get("seen")
    if len(exp.demos) > 1 and seen:
        from lovmm.eval.plots import plot_tsr_against_n

        series: dict[str, list[tuple[int, float, float, float]]] = {}
        for row, ms in seen["methods"].items():
            n = report.row_n(row)
            if ms and n is not None and not row.endswith((protocol.LAST, protocol.EARLIER)):
                series.setdefault(report.label(rep, row.split("@n")[0]), []).append(
                    (int(n), ms["mean"], ms["ci95"][0], ms["ci95"][1]))
        # Fig. 5 is about n: a method tested at one n only (a grid's Table III ablations) is left out
        series = {k: v for k, v in series.items() if len(v) > 1} or series
        paper = report.PAPER_LOVMM_MEAN if exp.name in report.PAPER_TABLE_EXPERIMENTS else None
        plot_tsr_against_n(series, out / "fig5_tsr_vs_demos.png", title=f"{exp.name}: mean TSR against demos per task (95 % interval: seeds x episodes)", reference=paper)
    md = report.markdown(rep)
    atomic_write_json(out / f"{exp.name}.json", rep)
    atomic_write_bytes(out / f"{exp.name}.md", md.encode())
    if publish:
        results = xcfg.REPO / "benchmarks" / "results"
        atomic_write_json(results / f"{exp.name}.json", rep)
        atomic_write_bytes(results / f"{exp.name}.md", md.encode())
        publish_figures(exp, results)
    return out / f"{exp.name}.md"


def publish_figures(exp: xcfg.Experiment, results: Path) -> list[Path]:
    """Beside the published report: Fig. 5 (``<name>_fig5_tsr_vs_demos.png``) and each set's paper
    tables and phase breakdowns, Markdown and pictures (``<name>_tables/<set>/``; the per-episode CSV
    and JSON stay in the experiment's folder). A set's old published files are replaced."""
    import shutil

    from lovmm.core.atomic import atomic_write_bytes

    written = []
    fig = exp.root / "fig5_tsr_vs_demos.png"
    if fig.is_file():
        written.append(results / f"{exp.name}_fig5_tsr_vs_demos.png")
        atomic_write_bytes(written[-1], fig.read_bytes())
    for name in exp.sets:
        src = exp.root / "tables" / name
        if not src.is_dir():
            continue
        dst = results / f"{exp.name}_tables" / name
        if dst.is_dir():
            shutil.rmtree(dst)
        for f in sorted(src.glob("*")):
            if f.suffix in (".md", ".png"):
                written.append(dst / f.name)
                atomic_write_bytes(written[-1], f.read_bytes())
    return written


def run_study(args: argparse.Namespace, extra: list[str]) -> int:
    """A study config (``study: NAME``): ``lovmm.eval.studies.NAME.main`` with the config's arguments."""
    import importlib

    study = xcfg.load_study(args.config, tiny=args.tiny)
    argv = [*study["args"], *(["--out", args.out] if args.out else []), *extra]
    print(f"experiment {study['study']}: lovmm.eval.studies.{study['study']} {shlex.join(argv)}", flush=True)
    if args.dry_run:
        return 0
    return int(importlib.import_module(f"lovmm.eval.studies.{study['study']}").main(argv) or 0)


def run(args: argparse.Namespace, argv: list[str]) -> int:
    extra: list[str] = []
    if "--" in argv:
        extra = argv[argv.index("--") + 1:]
    if xcfg.is_study(args.config):
        return run_study(args, extra)
    exp = xcfg.load_experiment(args.config, tiny=args.tiny, sets=args.sets, out=args.out)
    exp.fit_args += extra  # `-- --trainer.devices=4 --trainer.strategy=ddp`: every fit (new runs: part of their key)
    cores = os.cpu_count() or 1
    parallel = args.parallel or exp.parallel or cores
    backend = args.backend or exp.backend
    if args.status:
        print("\n".join(status_lines(exp, parallel)), flush=True)
        return 0
    pool = Pool(backend, parallel=parallel, threads=exp.threads, cwd=xcfg.REPO, dry=args.dry_run,
                ray_address=args.ray_address)
    t0 = time.time()
    n_runs = len(protocol.runs(exp))
    print(f"experiment {exp.name}: {len(exp.methods)} method(s), {n_runs} training run(s) of "
          f"{exp.budget_minutes:g} CPU min, {parallel} job(s) at once on {backend}; out {exp.out}", flush=True)
    print(f"experiment {exp.name}: estimated wall time on {cores} core(s): "
          f"{estimate_hours(exp, cores, parallel):.1f} h (rough: {EST_SECONDS} s per unit, quiet machine)", flush=True)
    want = PHASES if args.phase == "all" else (args.phase,)
    if "demos" in want:
        pool.run("demos", shard_of(protocol.demo_jobs(exp), args.shard))
    if "fit" in want:
        pool.run("fit", shard_of(protocol.fit_jobs(exp), args.shard))
        short = [] if args.dry_run else protocol.short_fits(exp)
        if short:
            raise JobError(f"the wall-clock cap stopped {', '.join(short)} before the CPU budget; rerun the same "
                           "command (with a larger fit.wall_cap on a crowded machine) to top them up from last.ckpt")
    if "select" in want:
        if exp.select_by == "val_loss":
            print("## select: by the validation loss each run's checkpoints recorded", flush=True)
            if not args.dry_run:
                protocol.select_by_val_loss(exp)
        else:
            pool.run("select", shard_of(protocol.select_jobs(exp), args.shard))
    if "test" in want:
        pool.run("test", shard_of(protocol.test_jobs(exp), args.shard))
    if "review" in want and not args.dry_run:
        for md in review_sets(exp, strips=args.strips):
            print(f"experiment {exp.name}: review {md}", flush=True)
    if "report" not in want or args.dry_run or args.shard:
        return 0
    print("## report", flush=True)
    rep = report.build_report(exp, pool.seconds | {"total": round(time.time() - t0, 1)}, plan(exp), pool.ran,
                              "lovmm experiment " + shlex.join(argv))
    rep["wall_per_phase"] = phase_walls(exp)
    md = write_outputs(exp, rep, args.publish)
    print(md.read_text())
    print(f"experiment {exp.name}: report {md}", flush=True)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm experiment`` (argv without the verb)."""
    from lovmm.errors import exit_on_user_error

    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv[:argv.index("--")] if "--" in argv else argv)
    return exit_on_user_error(lambda a: run(args, a), argv, "lovmm experiment")
