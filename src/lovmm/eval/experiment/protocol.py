"""The paper's protocol as jobs: demos -> fit under a CPU time budget -> checkpoint selection -> test sets.

Each phase is a list of :class:`lovmm.eval.jobs.Job` (``lovmm demos``, ``lovmm fit``, ``lovmm eval``)
that :class:`lovmm.eval.jobs.Pool` runs. A run's folder name carries the content key of its fit
command and configs (``train/<method>/n10-seed0-<key>``), so a changed config trains a new run and
everything after it is new too; an unchanged one is never redone. A fit that stopped (killed, or
the wall-clock cap) resumes from its ``last.ckpt``; ``lovmm eval`` resumes finished episodes.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.eval.experiment.config import REPO, Borrow, Experiment, ExperimentConfigError
from lovmm.eval.jobs import Job, JobError, content_key
from lovmm.models.checkpoints import budget_used, find_checkpoint

LAST = "@last"  # the suffix of a row tested with each run's last.ckpt beside its selected checkpoint
EARLIER = "@earlier"  # the suffix of a row of runs that an earlier fit command of the same method, seed and n wrote


@dataclass(frozen=True)
class Run:
    """One training run: a method, a training seed and a number of demos per task."""

    method: str
    seed: int
    n: int
    key: str  # the content key of its fit command and configs
    # a run borrowed from another experiment (``borrow``): trained, chosen and tested there, reported here
    borrow: Borrow | None = field(default=None, compare=False, hash=False)

    @property
    def label(self) -> str:
        return f"{self.method}-seed{self.seed}"

    def folder(self, exp: Experiment, phase: str, *sub: str) -> Path:
        root = exp.root if self.borrow is None else self.borrow.experiment.root
        return root / phase / Path(*sub) / self.method / f"n{self.n}-seed{self.seed}-{self.key[:8]}"


def _text(path: Path) -> str:
    """A file's text ("" when it does not exist): what a job's content key takes from the job it follows."""
    return path.read_text() if path.is_file() else ""


def letters_to_tasks(letters: str) -> list[str]:
    from lovmm.task_table import BY_LETTER

    return [BY_LETTER[x].name for x in letters]


def set_tasks(exp: Experiment, tasks: str) -> str:
    """An evaluation set's ``--tasks``: ``seen``/``unseen`` are the experiment's letters,
    ``tabletop:seen``/``tabletop:unseen`` their tabletop versions, anything else as given."""
    from lovmm.task_table import BY_LETTER

    kind, _, which = tasks.rpartition(":")
    letters = {"seen": exp.seen, "unseen": exp.unseen}.get(which)
    if letters is None:
        return tasks
    return ",".join(BY_LETTER[x].tabletop for x in letters) if kind == "tabletop" else ",".join(letters)


def _protocol_flags(exp: Experiment) -> list[str]:
    return (["--embedder", exp.embedder] if exp.embedder else []) + ([] if exp.extra_step else ["--no-extra-step"])


# --- demos ---------------------------------------------------------------------------------------


def demo_jobs(exp: Experiment) -> list[Job]:
    """``lovmm demos`` of every seen task, up to the largest n (``lovmm demos`` itself resumes)."""
    out = exp.root
    jobs = []
    for letter, task in zip(exp.seen, letters_to_tasks(exp.seen)):
        for split, n in (("train", max(exp.demos)), ("val", exp.val_demos)):
            if n <= 0:
                continue
            args = ["demos", "--task", task, "--split", split, "--n", str(n), "--out", str(out / "demos"), "--quiet",
                    *(["--embedder", exp.embedder] if exp.embedder else [])]
            jobs.append(Job(f"{letter}-{split}", args, out / "logs" / f"demos-{letter}-{split}.log",
                            out / "demos" / ".done" / f"{letter}-{split}.json"))
    return jobs


# --- fit -----------------------------------------------------------------------------------------

RUN_DIR = "{run_dir}"  # the run folder inside a fit command, filled in after its content key is known


def _changes_data(config: str) -> bool:
    """Whether a config file (a repository path, as ``Method.configs`` holds) sets anything of ``data``."""
    from lovmm.config import load_yaml_config

    return bool(load_yaml_config(Path(config) if Path(config).is_absolute() else REPO / config).get("data"))


def _with_data_config(configs: list[str], data_config: str) -> list[str]:
    """A method's configs with the experiment's data config among them. After the base config (the
    first) and before the method's changes when a change sets data (``no_aug.yaml``'s
    ``augmentations: [none]``, which the data config would set back); else last, where it always was,
    so the commands and content keys of the methods that leave the data alone stay as they were."""
    configs = list(configs)
    if any(_changes_data(c) for c in configs[1:]):
        return [*configs[:1], data_config, *configs[1:]]
    return [*configs, data_config]


def _fit_args(exp: Experiment, method: str, seed: int, n: int) -> list[str]:
    m = exp.methods[method]
    hms = time.strftime("%H:%M:%S", time.gmtime(int(exp.budget_minutes * 60 * exp.wall_cap)))
    args = ["fit"]
    for c in [*_with_data_config(m.configs, exp.data_config), *([exp.logger] if exp.logger else [])]:
        args += ["--config", c]
    every = exp.ckpt_every
    args += [
        f"--method={method}",
        f"--seed_everything={seed}", f"--data.init_args.seed={seed}",
        f"--data.init_args.root={exp.root / 'demos'}",
        "--data.init_args.tasks=[" + ",".join(letters_to_tasks(exp.seen)) + "]",
        f"--data.init_args.n_demos={n}", f"--data.init_args.n_val_demos={exp.val_demos}",
        f"--data.init_args.batch_size={exp.batch_size}",
        f"--trainer.max_steps={exp.max_steps}",
        # the budget is CPU time (the same compute per run on a shared machine), with a wall-clock
        # cap at wall_cap times it in case a run is starved
        "--trainer.callbacks+=lovmm.models.callbacks.CpuTimeBudget",
        f"--trainer.callbacks.minutes={exp.budget_minutes}", f"--trainer.max_time=00:{hms}",
        f"--trainer.val_check_interval={min(every, 250)}", "--trainer.limit_val_batches=8",
        f"--trainer.log_every_n_steps={min(every, 50)}", "--trainer.enable_progress_bar=false",
        f"--trainer.default_root_dir={RUN_DIR}", f"--trainer.logger.init_args.save_dir={RUN_DIR}",
        f"--checkpoint.dirpath={RUN_DIR}/checkpoints", f"--checkpoint.every_n_train_steps={every}",
        "--checkpoint.save_top_k=-1", "--checkpoint.filename=step-{step}",
        *exp.fit_args,
    ]
    return args


def runs(exp: Experiment) -> list[Run]:
    """Every training run of this experiment, in the order of the config (method, then seed, then n; a
    method's own ``n`` list, when it has one, picks which of ``demos.train`` it trains on), less the
    ones it borrows (:func:`borrowed_runs`)."""
    out = []
    for method, m in exp.methods.items():
        for seed in m.seeds:
            for n in exp.demos:
                if (m.n is None or n in m.n) and exp.borrowed(method, n) is None:
                    out.append(Run(method, seed, n, _content_of(exp, method, seed, n)))
    return out


def run_folder_keys(parent: Path, seed: int, n: int) -> list[str]:
    """The 8-character content keys of the run folders ``n{n}-seed{seed}-<key>`` under a method's
    ``train`` folder, sorted."""
    return sorted(k for p in parent.glob(f"n{n}-seed{seed}-*")
                  if p.is_dir() and len(k := p.name.rsplit("-", 1)[1]) == 8)


def borrowed_runs(exp: Experiment) -> list[Run]:
    """The runs ``borrow`` takes from other experiments: every seed the other experiment trained of each
    shared method at the borrowed n. A run's folder there is the one its content key names; a run keyed
    by an older lovmm (whose keys held the checkout's absolute path, e.g. Table I v4's) is found as the
    one folder ``n{n}-seed{s}-<key>`` of that method and seed."""
    out = []
    for b in exp.borrow:
        other = b.experiment
        for method in b.methods:
            m = other.methods[method]
            for seed in m.seeds:
                for n in b.n:
                    if m.n is not None and n not in m.n:
                        continue
                    key = _content_of(other, method, seed, n)
                    parent = other.root / "train" / method
                    if not (parent / f"n{n}-seed{seed}-{key[:8]}").is_dir():
                        found = run_folder_keys(parent, seed, n)
                        if len(found) > 1:
                            raise ExperimentConfigError(
                                f"borrow from {other.name}: {method} seed {seed} n = {n} has {len(found)} runs in "
                                f"{parent} ({', '.join(f'n{n}-seed{seed}-{k}' for k in found)}); keep the one its report used")
                        key = found[0] if found else key
                    out.append(Run(method, seed, n, key, borrow=b))
    return out


def earlier_runs(exp: Experiment) -> list[Run]:
    """The finished runs in this experiment's folder that its fit commands no longer write: for each
    run, every other ``n{n}-seed{s}-<key>`` folder of its method with a done marker (an earlier version
    of the protocol trained it; e.g. the grid's no-augmentation runs before the data-config order was
    fixed). The report gives their episodes, where an evaluation wrote them, beside the current rows;
    nothing runs them again."""
    out = []
    for run in runs(exp):
        parent = exp.root / "train" / run.method
        out += [Run(run.method, run.seed, run.n, key) for key in run_folder_keys(parent, run.seed, run.n)
                if key != run.key[:8] and (parent / f"n{run.n}-seed{run.seed}-{key}" / "done.json").is_file()]
    return out


def saved_config_differences(exp: Experiment, earlier: Run, current: Run) -> dict[str, dict[str, Any]]:
    """The keys (dotted) whose values differ between two runs' saved ``config.yaml`` (Lightning's copy
    of the merged fit config), their own folders' paths left out; {} when either has none."""
    import yaml

    def flat(d: Any, prefix: str = "") -> dict[str, Any]:
        if isinstance(d, dict):
            return {k: v for key, val in d.items() for k, v in flat(val, f"{prefix}{key}.").items()}
        return {prefix[:-1]: d}

    def saved(run: Run) -> dict[str, Any] | None:
        d = run.folder(exp, "train")
        found = sorted(d.glob("*/version_*/config.yaml"))
        if not found:
            return None
        text = found[-1].read_text().replace(str(d), "<run>")
        return flat(yaml.safe_load(text) or {})

    a, b = saved(earlier), saved(current)
    if a is None or b is None:
        return {}
    return {k: {"earlier": a.get(k), "current": b.get(k)} for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)}


def _content_of(exp: Experiment, method: str, seed: int, n: int) -> str:
    """The content key of a run: its fit command (outside the output folder) and its configs' bytes
    (read from this checkout; the key is the same in any clone or worktree at any path)."""
    args = [a.replace(str(exp.root), "<out>") for a in _fit_args(exp, method, seed, n)]
    return content_key(args, root=REPO)


def fit_jobs(exp: Experiment, fresh: bool = False) -> list[Job]:
    """``lovmm fit`` of every run; one that stopped resumes from its last.ckpt (``fresh``: as from scratch)."""
    jobs = []
    for run in runs(exp):
        d = run.folder(exp, "train")
        args = [a.replace(RUN_DIR, str(d)) for a in _fit_args(exp, run.method, run.seed, run.n)]
        last = None if fresh else find_checkpoint(d / "checkpoints", "last")
        job = Job(f"{run.label}-n{run.n}", args, exp.root / "logs" / f"fit-{run.label}-n{run.n}.log",
                  d / "done.json", key=run.key)
        if last is not None and last.name.startswith("last"):
            job.resume_args = [f"--ckpt_path={last}"]  # weights, optimiser, step and the budget's elapsed time
        jobs.append(job)
    return jobs


def short_fits(exp: Experiment) -> list[str]:
    """The finished fit processes that stopped before their CPU budget (the wall-clock cap): their done
    markers are removed so the next invocation tops them up from last.ckpt."""
    short = []
    for job, run in zip(fit_jobs(exp, fresh=True), runs(exp)):
        last = find_checkpoint(run.folder(exp, "train") / "checkpoints", "last")
        if not job.finished() or last is None:
            continue
        used, steps = budget_used(last)
        if used < 0.99 * exp.budget_minutes and steps < exp.max_steps:
            job.done.unlink()
            short.append(f"{run.label}-n{run.n} ({used:.2f} of {exp.budget_minutes:g} CPU min, step {steps})")
    return short


# --- selection -----------------------------------------------------------------------------------


def select_jobs(exp: Experiment) -> list[Job]:
    """``lovmm eval --select`` of each run's checkpoints on validation episodes of the seen tasks
    (none when ``select.by`` is the validation loss: :func:`select_by_val_loss` decides from the run)."""
    if exp.select_by != "episodes":
        return []
    jobs = []
    for run in runs(exp):
        sel = run.folder(exp, "select")
        args = ["eval", "--select", str(run.folder(exp, "train") / "checkpoints"), "--tasks", ",".join(exp.seen),
                "--split", "val", "--episodes", str(exp.select_episodes), "--method", run.label,
                "--n", str(run.n), "--threads", "1", "--out", str(sel), "--no-progress", *_protocol_flags(exp)]
        # a fit topped up later (its done marker rewritten) makes this selection a new job
        key = content_key([*args, _text(run.folder(exp, "train") / "done.json")], root=REPO)
        jobs.append(Job(f"{run.label}-n{run.n}", args, exp.root / "logs" / f"select-{run.label}-n{run.n}.log",
                        sel / "done.json", key=key))
    return jobs


def select_by_val_loss(exp: Experiment) -> None:
    """Each run's checkpoint with the lowest validation loss (its ModelCheckpoint's record), written as
    ``selection.json`` and ``best.ckpt`` like a selection on episodes (scores: minus the loss)."""
    import os

    from lovmm.core.atomic import atomic_write_json
    from lovmm.models.checkpoints import load_checkpoint

    for run in runs(exp):
        sel = run.folder(exp, "select")
        last = find_checkpoint(run.folder(exp, "train") / "checkpoints", "last")
        if last is None:
            raise JobError(f"select: {run.label}-n{run.n} has no checkpoint; run its fit first")
        state = next((v for k, v in (load_checkpoint(last).get("callbacks") or {}).items()
                      if k.startswith("ModelCheckpoint")), {})
        scores = {str(Path(p).resolve()): -float(v) for p, v in (state.get("best_k_models") or {}).items()
                  if Path(p).is_file()}
        if not scores:
            raise JobError(f"select: {run.label}-n{run.n}'s checkpoints record no validation loss; "
                           "use select.by: episodes")
        best = max(scores, key=lambda p: scores[p])
        entries = [{"checkpoint": p, "mean_tsr": None, "val_loss": -v} for p, v in sorted(scores.items())]
        entries.append({"checkpoint": str(last.resolve()), "mean_tsr": None, "val_loss": None})
        sel.mkdir(parents=True, exist_ok=True)
        link = sel / "best.ckpt"
        if link.is_symlink() or link.exists():
            link.unlink()
        os.symlink(best, link)
        atomic_write_json(sel / "selection.json", {"best": {"checkpoint": best, "mean_tsr": None,
                                                            "val_loss": -scores[best]},
                                                   "scores": entries, "by": "val_loss"})


def selection_of(exp: Experiment, run: Run) -> dict[str, Any] | None:
    path = run.folder(exp, "select") / "selection.json"
    return json.loads(path.read_text()) if path.is_file() else None


# --- test ----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Model:
    """A tested model: its report row, checkpoint spec, training run (None: untrained) and n."""

    row: str
    spec: str
    run: Run | None
    n: int


def row_name(exp: Experiment, method: str, n: int) -> str:
    """A report row: the method, with its n when the experiment is a demo-count grid."""
    return method if len(exp.demos) == 1 else f"{method}@n{n}"


def models(exp: Experiment, with_last: bool = False) -> list[Model]:
    """Every tested model: each run's selected checkpoint, each run's last.ckpt (``with_last``), untrained."""
    every = runs(exp) + borrowed_runs(exp)
    out = [Model(row_name(exp, r.method, r.n), str(r.folder(exp, "select") / "best.ckpt"), r, r.n) for r in every]
    if with_last:
        for r in every:
            last = find_checkpoint(r.folder(exp, "train") / "checkpoints", "last")
            spec = str(last) if last is not None else str(r.folder(exp, "train") / "checkpoints" / "last.ckpt")
            out.append(Model(row_name(exp, r.method, r.n) + LAST, spec, r, r.n))
    if exp.untrained:
        out.append(Model("untrained", exp.untrained, None, 0))
    return out


def eval_folder(exp: Experiment, set_name: str, model: Model) -> Path:
    """Where a model's episodes of a set are (a borrowed run's: the other experiment's mapped set)."""
    if model.run is None:
        return exp.root / "eval" / set_name / model.row
    if model.run.borrow is not None:
        set_name = model.run.borrow.sets[set_name]
    folder = model.run.folder(exp, "eval", set_name)
    return folder.with_name(folder.name + "-last") if model.row.endswith(LAST) else folder


def evaluated_folders(exp: Experiment, set_name: str) -> list[Path]:
    """The evaluation folders of a set's models that hold results (a ``run.json``), once each: a
    borrowed run's where it lies."""
    return list(dict.fromkeys(f for m in set_models(exp, set_name)
                              if ((f := eval_folder(exp, set_name, m)) / "run.json").is_file()))


def set_models(exp: Experiment, set_name: str) -> list[Model]:
    """The models an evaluation set tests: every model (with each run's last.ckpt on ``seen`` when
    ``test_last``), less the trained ones whose n the set's ``n`` list or whose method its ``methods``
    list leaves out."""
    return [m for m in models(exp, with_last=exp.test_last and set_name == "seen") if _in_set(exp, set_name, m)]


def _in_set(exp: Experiment, set_name: str, m: Model) -> bool:
    """Whether a set tests a model: untrained always; a run when the set's ``n`` and ``methods`` lists
    (where it has them) include it and, when borrowed, its borrow maps the set."""
    s = exp.sets[set_name]
    return m.run is None or ((s.n is None or m.n in s.n) and (s.methods is None or m.run.method in s.methods)
                             and (m.run.borrow is None or set_name in m.run.borrow.sets))


def earlier_models(exp: Experiment, set_name: str) -> list[Model]:
    """The selected checkpoints of :func:`earlier_runs` whose method and n the set tests (rows
    ``<row>@earlier``); reported where their episodes are, never tested by this experiment."""
    every = [Model(row_name(exp, r.method, r.n) + EARLIER, str(r.folder(exp, "select") / "best.ckpt"), r, r.n)
             for r in earlier_runs(exp)]
    return [m for m in every if _in_set(exp, set_name, m)]


def is_borrowed(model: Model) -> bool:
    """Whether a model's episodes come from another experiment (nothing of it runs here)."""
    return model.run is not None and model.run.borrow is not None


def test_jobs(exp: Experiment) -> list[Job]:
    """``lovmm eval`` of every model on every evaluation set (``lovmm eval`` resumes finished episodes)."""
    return [j for name in exp.sets for j in set_test_jobs(exp, name)]


def set_test_jobs(exp: Experiment, set_name: str) -> list[Job]:
    """The ``lovmm eval`` jobs of one evaluation set: every model it tests that is not borrowed."""
    s = exp.sets[set_name]
    tasks = set_tasks(exp, s.tasks)
    if not tasks:
        return []
    jobs = []
    for model in (m for m in set_models(exp, s.name) if not is_borrowed(m)):
        # each tested model its own name (a run's last.ckpt row too: `lovmm eval` keys episodes by it)
        label = model.row if model.run is None else f"{model.row}-seed{model.run.seed}"
        folder = eval_folder(exp, s.name, model)
        args = ["eval", "--checkpoint", model.spec, "--tasks", tasks, "--episodes", str(s.episodes_of(model.n)),
                "--split", "test", "--method", label, "--n", str(model.n), "--threads", "1",
                "--out", str(folder), "--no-progress", *_protocol_flags(exp),
                *(["--nav", s.nav] if s.nav != "map" else []),
                *(["--no-extra-step"] if not s.extra_step and exp.extra_step else [])]
        name = f"{s.name}-{model.row}" + ("" if model.run is None else f"-seed{model.run.seed}")
        # a new selection of the run (another chosen checkpoint behind best.ckpt) makes this a new job
        upstream = "" if model.run is None else _text(model.run.folder(exp, "select") / "selection.json")
        jobs.append(Job(name, args, exp.root / "logs" / f"test-{name}.log", folder / "done.json",
                        key=content_key([*args, upstream], root=REPO)))
    return jobs


def eval_job_episodes(job: Job, finished: bool, times: int = 1) -> tuple[int, int]:
    """A ``lovmm eval`` job's episodes written so far (a running one writes one file per finished
    episode) and the episodes it writes in all (tasks x ``--episodes`` x ``times``: a selection job
    runs them once per checkpoint); ``finished``: its done marker holds (``job.finished()``)."""
    args = job.args
    tasks = [t for t in args[args.index("--tasks") + 1].split(",") if t]
    want = len(tasks) * int(args[args.index("--episodes") + 1]) * times
    if finished:
        return want, want
    out = Path(args[args.index("--out") + 1])
    return (min(want, sum(1 for _ in out.rglob("episodes/*/*.json"))) if out.is_dir() else 0), want


def set_progress(exp: Experiment) -> dict[str, dict[str, int]]:
    """Per evaluation set, how far its test jobs are: ``jobs`` and ``done`` (its own jobs, borrowed
    models left out: they were tested in full where they come from), ``episodes`` written and
    ``planned``. A set is complete when ``done == jobs``."""
    out = {}
    for name in exp.sets:
        jobs = set_test_jobs(exp, name)
        done = {j.name: j.finished() for j in jobs}
        counts = [eval_job_episodes(j, done[j.name]) for j in jobs]
        out[name] = {"jobs": len(jobs), "done": sum(done.values()),
                     "episodes": sum(c[0] for c in counts), "planned": sum(c[1] for c in counts)}
    return out
