"""``lovmm quickstart``: the README's main job, on a CPU, with no downloads, in about ten minutes.

Stages (each one's size is a flag, so a test runs the whole job in a minute or two):

1. ``lovmm demos --task T``: a few household demonstrations (the paper's D_i) of two seen OVMM
   tasks (A and F by default; train and val): the robot starts at a random pose, navigates with
   the map and records the oracle's steps with its own view;
2. ``lovmm fit --config configs/tiny.yaml --config configs/data/demos_household.yaml`` on them
   for a fixed number of steps (CLIPort's multi-task sampling);
3. ``lovmm eval`` of the trained checkpoint (and of the untrained model, for comparison) on a
   few test episodes of the household version of each task (robot's own view, map navigation,
   the paper's extra pick-and-place step); the TSR table, its labels and the phase breakdown;
4. the affordance figure of the trained model and an episode strip of one test episode of the
   first task's tabletop version (the same workspace, the robot at its standing pose);
5. ``lovmm run``: one full household instruction (``--ovmm-task``, Task-F by default) with the
   trained checkpoint (parse, map, navigate, observe, act), its strip and the map with the
   driven path;
6. a report folder (README.md, index.html, the table as Markdown and CSV, the PNGs) whose
   path is printed at the end.
"""

from __future__ import annotations

import argparse
import html
import re
import shlex
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.core.atomic import atomic_write_bytes, atomic_write_json
from lovmm.errors import exit_on_user_error
from lovmm.eval.episodes import EvalError
from lovmm.models.checkpoints import find_checkpoint

REPO = Path(__file__).resolve().parents[2]
# Task-A and Task-F: the household tasks the quickstart trains on (one single-workspace, one cross-workspace).
DEFAULT_TASKS = ("bedroom-sofa-pack-boxes", "livingroom-carpet-bed-put-block-in-bowl")
# The household task of the OVMM stage: Task-F, one of the training tasks.
DEFAULT_OVMM_TASK = "livingroom-carpet-bed-put-block-in-bowl"


def config_path(name: str) -> str:
    """A config file: as given when it exists, else under the repository's configs/."""
    p = Path(name)
    if p.is_file():
        return str(p)
    for cand in (REPO / name, REPO / "configs" / name):
        if cand.is_file():
            return str(cand)
    raise EvalError(f"config {name} not found (looked in the working directory and {REPO / 'configs'})")


@dataclass
class Report:
    """What the quickstart found, stage by stage, for the report folder."""

    out: Path
    threads: int | None = None
    started: float = field(default_factory=time.time)
    stages: list[dict[str, Any]] = field(default_factory=list)
    commands: list[str] = field(default_factory=list)
    images: list[tuple[str, str]] = field(default_factory=list)  # (file, caption)
    sections: list[tuple[str, str]] = field(default_factory=list)  # (title, markdown)

    def stage(self, name: str, seconds: float, **info: Any) -> None:
        self.stages.append({"stage": name, "seconds": round(seconds, 1), **info})


def say(msg: str) -> None:
    """A progress line (stderr, so stdout ends with just the report path)."""
    print(f"[quickstart] {msg}", file=sys.stderr, flush=True)


def _run(args: list[str], log: Path, report: Report, done: Path) -> None:
    """Run one ``lovmm`` command (``args`` without ``lovmm``) through the job pool, its output in ``log``."""
    from lovmm.eval.jobs import Job, JobError, Pool

    job = Job(args[0], args, log, done)
    report.commands.append(shlex.join(job.argv))
    try:
        Pool("local", threads=report.threads or 1, quiet=True).run(args[0], [job])
    except JobError as exc:
        raise EvalError(str(exc)) from None


def stage_demos(args: argparse.Namespace, report: Report) -> Path:
    """Household oracle demos of the tasks (train + val; map navigation, the robot's own view), resumable."""
    from lovmm.demos import make as sim_demos

    root = report.out / "demos"
    t0 = time.time()
    for task in args.tasks:
        for split, n in (("train", args.demos), ("val", args.val_demos)):
            if n <= 0:
                continue
            argv = ["--task", task, "--split", split, "--n", str(n), "--out", str(root), "--quiet"]
            if args.embedder:
                argv += ["--embedder", args.embedder]
            report.commands.append("lovmm demos " + shlex.join(argv))
            rc = sim_demos.main(argv)
            if rc:
                raise EvalError(f"`lovmm demos {shlex.join(argv)}` failed with exit code {rc}")
    report.stage("demos", time.time() - t0, tasks=list(args.tasks), train_per_task=args.demos, val_per_task=args.val_demos)
    return root


DEMO_DATA_CONFIG = "configs/data/demos_household.yaml"


def fit_argv(config: list[str], demos: Path, tasks: list[str], n: int, n_val: int, steps: int, train_dir: Path,
             max_minutes: float | None, extra: list[str], batch_size: int = 8) -> list[str]:
    """The ``lovmm fit`` argument list of a quickstart-sized training run on demo folders."""
    argv = ["fit"]
    for c in config:
        argv += ["--config", c]
    argv += [
        "--method=lovmm",  # stored in its checkpoints (lovmm.models.checkpoints.checkpoint_identity)
        "--config", config_path(DEMO_DATA_CONFIG),
        f"--data.init_args.root={demos}",
        "--data.init_args.tasks=[" + ",".join(tasks) + "]",
        f"--data.init_args.n_demos={n}",
        f"--data.init_args.batch_size={batch_size}",
        f"--trainer.max_steps={steps}",
        f"--trainer.val_check_interval={max(1, min(steps, 100))}",
        "--trainer.limit_val_batches=4",
        f"--trainer.log_every_n_steps={max(1, min(steps, 20))}",
        f"--trainer.default_root_dir={train_dir}",
        f"--trainer.logger.init_args.save_dir={train_dir}",
        f"--checkpoint.dirpath={train_dir / 'checkpoints'}",
        # also save on the step grid, so last.ckpt holds the final step (validation does not run on it)
        f"--checkpoint.every_n_train_steps={max(1, min(steps, 100))}",
    ]
    if n_val > 0:
        argv.append(f"--data.init_args.n_val_demos={n_val}")
    if max_minutes:
        argv.append("--trainer.max_time=00:" + time.strftime("%H:%M:%S", time.gmtime(int(max_minutes * 60))))
    return argv + extra


def stage_fit(args: argparse.Namespace, demos: Path, report: Report) -> Path:
    """Train the tiny config for a fixed step budget; the checkpoint it wrote."""
    train_dir = report.out / "train"
    ckpt = find_checkpoint(train_dir, "last")
    t0 = time.time()
    if ckpt is None or not (train_dir / "fit_done.json").is_file():
        configs = [config_path(c) for c in args.config]
        # the demos as written (320 x 160): the data config resizes them to the model's image_shape
        argv = fit_argv(configs, demos, list(args.tasks), args.demos, args.val_demos,
                        args.steps, train_dir, args.train_minutes, args.fit_arg, args.batch_size)
        if ckpt is not None:
            argv.append(f"--ckpt_path={ckpt}")
        _run(argv, report.out / "logs" / "fit.log", report, train_dir / "fit_job.json")
        ckpt = find_checkpoint(train_dir, "last")
        if ckpt is None:
            raise EvalError(f"lovmm fit wrote no checkpoint under {train_dir}; see {report.out / 'logs' / 'fit.log'}")
        atomic_write_json(train_dir / "fit_done.json", {"checkpoint": str(ckpt), "steps": args.steps})
    report.stage("fit", time.time() - t0, config=list(args.config), steps_cap=args.steps,
                 steps_trained=trained_steps(ckpt), checkpoint=str(ckpt))
    return ckpt


def trained_steps(ckpt: Path) -> int | None:
    """The optimisation steps a Lightning checkpoint was saved at (None when it does not say)."""
    import torch

    try:
        step = torch.load(ckpt, map_location="cpu", weights_only=True).get("global_step")
    except Exception:  # noqa: BLE001 - a checkpoint without the counter still evaluates
        return None
    return None if step is None else int(step)


def _eval_flags(args: argparse.Namespace) -> list[str]:
    """The ``lovmm eval`` / ``lovmm run`` options of the quickstart's OVMM protocol."""
    flags = [] if args.extra_step else ["--no-extra-step"]
    return flags + (["--embedder", args.embedder] if args.embedder else [])


def stage_eval(args: argparse.Namespace, ckpt: Path, report: Report) -> dict[str, Any]:
    """Evaluate the trained (and the untrained) model on the household tasks; write the TSR tables,
    their labels and the phase breakdown into the report."""
    from lovmm.eval.cli import write_tables_and_chart
    from lovmm.eval.runner import evaluate, mean_tsr

    t0 = time.time()
    folders = []
    results: dict[str, Any] = {}
    runs = [("lovmm-tiny", str(ckpt), args.demos, report.out / "eval" / "lovmm-tiny")]
    if args.compare_untrained:
        runs.append(("untrained-tiny", "untrained:" + "+".join(config_path(c) for c in args.config), 0,
                     report.out / "eval" / "untrained"))
    for method, spec, n, folder in runs:
        report.commands.append(shlex.join(["lovmm", "eval", "--checkpoint", spec, "--tasks", ",".join(args.tasks),
                                           "--episodes", str(args.episodes), *_eval_flags(args), "--out", str(folder)]))
        recs = evaluate(spec, list(args.tasks), args.episodes, folder, method=method, n=n, workers=args.workers,
                        max_steps=args.max_steps, progress=not args.no_progress, embedder=args.embedder,
                        extra_step=args.extra_step)
        folders.append(folder)
        results[method] = mean_tsr(recs)
    write_tables_and_chart(folders, report.out / "tables")
    md = (report.out / "tables" / "results_by_task.md").read_text()
    report.sections.append(("Task success rate (household tasks, the robot's own view, map navigation; test episodes)", md))
    phases = (report.out / "tables" / "phases.md").read_text()
    block = phases[phases.index("### Where episodes fail: Task success rate by task"):]
    report.sections.append(("Where the episodes fail", block.split("\n", 1)[1].strip()))
    atomic_write_bytes(report.out / "phases.png", (report.out / "tables" / "phases.png").read_bytes())
    report.images.append(("phases.png", "Where episodes fail: the share of test episodes past each phase, per table"))
    report.stage("eval", time.time() - t0, mean_tsr=results, episodes_per_task=args.episodes)
    return results


def stage_figures(args: argparse.Namespace, ckpt: Path, report: Report) -> None:
    """The affordance figure and an episode strip of the trained model on one test episode of the first
    task's tabletop version (its household workspace, the robot at the canonical standing pose)."""
    from lovmm.eval.episodes import build_policy, run_tabletop_episode
    from lovmm.eval.plots import plot_affordance, plot_episode_strip
    from lovmm.eval.runner import eval_seeds
    from lovmm.eval.tasks import NAME_INDEX

    t0 = time.time()
    policy = build_policy(str(ckpt))
    task = NAME_INDEX[args.tasks[0]][0].tabletop
    seed = eval_seeds("test", 1)[0]
    record, frames = run_tabletop_episode(task, "test", seed, policy, max_steps=args.max_steps, keep_frames=True)
    if frames is None or not frames.actions:
        raise EvalError(f"the test episode of {task} (seed {seed}) took no step; nothing to draw")
    plot_affordance(frames.pick_obs[0], frames.place_obs[0], frames.actions[0], report.out / "affordance.png",
                    lang=frames.langs[0])
    report.images.append(("affordance.png", (f"Affordances of the trained model, {task}, test seed {seed}, step 1: "
                          "pick heatmap, place heatmaps over rotations, chosen SE(3) poses")))
    plot_episode_strip(frames, report.out / "episode_strip.png", title=f"{task} seed {seed}: TSR {record['tsr']:.2f}")
    report.images.append(("episode_strip.png", (f"Tabletop episode of the trained model ({task}, TSR {record['tsr']:.2f}); "
                          "red = pick, green = place")))
    report.stage("figures", time.time() - t0, task=task, seed=seed, tsr=record["tsr"])


def ovmm_argv(args: argparse.Namespace, ckpt: Path, out: Path) -> list[str]:
    """The ``lovmm run`` arguments of the household stage (without the verb).

    Without ``--instruction`` it runs the ``--ovmm-task`` episode's own Table V instruction,
    whose colours match the objects the seed put down.
    """
    if args.instruction is None:
        argv = ["--task", args.ovmm_task]
    else:
        from lovmm.sim.ovmm_tasks import ovmm_spec

        argv = [args.instruction, "--scene", args.scene or ovmm_spec(args.ovmm_task).scene]
    argv += ["--seed", str(args.ovmm_seed), "--checkpoint", str(ckpt), "--out", str(out), *_eval_flags(args)]
    if args.ovmm_max_steps is not None:
        argv += ["--max-steps", str(args.ovmm_max_steps)]
    return argv


def stage_ovmm(args: argparse.Namespace, ckpt: Path, report: Report) -> dict[str, Any]:
    """One household instruction end to end: ``lovmm run`` with the trained checkpoint, in this process."""
    from lovmm import run as lovmm_run

    t0 = time.time()
    out = report.out / "ovmm"
    argv = ovmm_argv(args, ckpt, out)
    report.commands.append(lovmm_run.command_line(argv))
    result = lovmm_run.run_argv(argv, log=lambda m: say("   " + m))
    for name, caption in (("strip", "OVMM episode strip"), ("map", "Vision-language map with the driven path")):
        src = result["pictures"].get(name)
        if src and Path(src).is_file():
            dst = report.out / f"ovmm_{name}{Path(src).suffix}"
            atomic_write_bytes(dst, Path(src).read_bytes())
            report.images.append((dst.name, f"{caption}: \"{result['instruction']}\""))
    lines = [f"Instruction: *{markdown_literal(result['instruction'])}*", "", f"Scene: `{result['scene']}`, task `{result['task']}`",
             "", "Parsed subtasks:", ""]
    for i, sub in enumerate(result["subtasks"], 1):
        lines.append(f"{i}. go to the '{sub['workspace']}', then '{sub['manipulation']}'")
    if result["failure_reasons"]:
        lines += ["", "Failures: " + "; ".join(result["failure_reasons"][:6])]
    lines += ["", f"**Task success rate: {float(result['tsr']):.2f}**", "",
              f"Command (writes the same `run.json`): `{result['command']}`"]
    report.sections.append(("One OVMM instruction in a household scene (`lovmm run`)", "\n".join(lines)))
    report.stage("ovmm", time.time() - t0, tsr=result["tsr"], scene=result["scene"])
    return result


# The report page's stylesheet: a readable column, bordered tables, images no wider than the page.
REPORT_CSS = """
body { font: 16px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       max-width: 64rem; margin: 2rem auto; padding: 0 1.2rem; color: #1f2328; }
h1, h2, h3 { line-height: 1.25; }
h2 { margin-top: 2.2rem; padding-bottom: .25rem; border-bottom: 1px solid #d0d7de; }
h3 { margin-top: 1.4rem; font-size: 1.05rem; }
table { border-collapse: collapse; margin: .8rem 0 1.2rem; }
th, td { border: 1px solid #d0d7de; padding: .3rem .65rem; vertical-align: top; text-align: left; }
td:last-child { overflow-wrap: anywhere; }
th { background: #f6f8fa; }
td { font-variant-numeric: tabular-nums; }
img { max-width: 100%; height: auto; }
figure { margin: 1.6rem 0; }
figcaption { margin-top: .35rem; font-size: .92rem; font-style: italic; color: #57606a; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, "DejaVu Sans Mono", monospace; font-size: .88em;
       background: #f6f8fa; padding: .1em .3em; border-radius: 4px; }
pre { background: #f6f8fa; padding: .8rem 1rem; border-radius: 6px; overflow-x: auto; line-height: 1.45; }
pre code { background: none; padding: 0; font-size: .85rem; }
"""

# Characters that start inline Markdown (emphasis, code, links, raw HTML, table cells, entities).
# (an underscore inside a word and an ampersand outside an entity are literal already, so they stay as written)
_MD_INLINE = re.compile(r"([\\`*\[\]<>|]|(?<![0-9A-Za-z])_|_(?![0-9A-Za-z])|&(?=#?\w+;))")
_NUMBER = re.compile(r"^[-+−]?\d+(?:\.\d+)?\s*%?$")
_NO_VALUE = {"", "–", "—", "-"}


def markdown_literal(text: str) -> str:
    """Text from outside (an instruction, a task or file name) that Markdown shows as it is written."""
    return _MD_INLINE.sub(r"\\\1", " ".join(str(text).split()))


def markdown_code(text: str) -> str:
    """A Markdown code span of any text (its delimiter longer than any backtick run inside)."""
    text = " ".join(str(text).split())
    ticks = "`" * (max((len(m) for m in re.findall(r"`+", text)), default=0) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{ticks}{pad}{text}{pad}{ticks}"


def _fence(lines: list[str], info: str = "") -> list[str]:
    """A fenced code block longer than any backtick run inside it (a command cannot close it)."""
    runs = [len(m) for ln in lines for m in re.findall(r"`+", ln)]
    fence = "`" * max(3, max(runs, default=0) + 1)
    return [fence + info, *lines, fence]


def wrap_command(command: str, width: int = 88) -> str:
    """A shell command broken before its options into lines of about ``width``, with ``\\`` continuations."""
    try:
        words = shlex.split(command)
    except ValueError:  # not shell syntax: shown as it is
        return command
    groups: list[str] = []  # an option with its value stays on one line
    for w in words:
        if groups and not w.startswith("-") and groups[-1].startswith("-") and " " not in groups[-1]:
            groups[-1] += " " + shlex.quote(w)
        else:
            groups.append(shlex.quote(w))
    lines = [groups[0]]
    for g in groups[1:]:
        if len(lines[-1]) + 1 + len(g) > width:
            lines.append("    " + g)
        else:
            lines[-1] += " " + g
    return " \\\n".join(lines)


def _detail(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return ", ".join(_detail(v) for v in value)
    if isinstance(value, dict):
        return ", ".join(f"{k} {_detail(v)}" for k, v in value.items())
    return f"{value:.2f}" if isinstance(value, float) else str(value)


def _align_numbers(tokens: list[Any]) -> None:
    """Right-align the table columns whose body cells are all numbers (or empty)."""
    i = 0
    while i < len(tokens):
        if tokens[i].type != "table_open":
            i += 1
            continue
        end = next(j for j in range(i, len(tokens)) if tokens[j].type == "table_close")
        cols: dict[int, list[tuple[Any, str | None]]] = {}  # column -> (cell-open token, body text or None for th)
        col = 0
        for j in range(i, end):
            t = tokens[j]
            if t.type == "tr_open":
                col = 0
            elif t.type in ("th_open", "td_open"):
                text = tokens[j + 1].content.replace("**", "").strip() if t.type == "td_open" else None
                cols.setdefault(col, []).append((t, text))
                col += 1
        for cells in cols.values():
            body = [text for _, text in cells if text is not None]
            if any(_NUMBER.match(x) for x in body) and all(_NUMBER.match(x) or x in _NO_VALUE for x in body):
                for t, _ in cells:
                    t.attrSet("style", "text-align:right")
        i = end + 1


def _figures(tokens: list[Any]) -> list[Any]:
    """An image paragraph followed by an emphasised paragraph becomes <figure> with its <figcaption>;
    the image links to its file (the full resolution of a figure scaled to the page)."""
    from markdown_it.token import Token

    def kinds(k: int) -> list[str]:
        return [c.type for c in tokens[k].children or []]

    out, i = [], 0
    while i < len(tokens):
        window = [t.type for t in tokens[i:i + 6]]
        if (window == ["paragraph_open", "inline", "paragraph_close"] * 2 and kinds(i + 1) == ["image"]
                and kinds(i + 4)[:1] == ["em_open"] and kinds(i + 4)[-1:] == ["em_close"]):
            image, caption = tokens[i + 1], tokens[i + 4]
            link = Token("link_open", "a", 1, attrs={"href": image.children[0].attrGet("src")})
            image.children = [link, image.children[0], Token("link_close", "a", -1)]
            caption.children = caption.children[1:-1]
            out += [Token("figure_open", "figure", 1, block=True), tokens[i + 1],
                    Token("figcaption_open", "figcaption", 1, block=True), caption,
                    Token("figcaption_close", "figcaption", -1, block=True), Token("figure_close", "figure", -1, block=True)]
            i += 6
        else:
            out.append(tokens[i])
            i += 1
    return out


def markdown_to_html(text: str, title: str) -> str:
    """A standalone HTML page of Markdown text: tables, emphasis, code, lists, images with captions.

    Raw HTML in the text is shown as text, never interpreted (``html`` off), and unsafe link
    targets (``javascript:`` ...) are not linked.
    """
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(text)
    _align_numbers(tokens)
    body = md.renderer.render(_figures(tokens), md.options, {})
    return ("<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{REPORT_CSS}</style></head>\n<body>\n{body}</body></html>\n")


def write_report(report: Report, args: argparse.Namespace) -> Path:
    """README.md, index.html (that Markdown as a page) and summary.json of the report folder."""
    total = time.time() - report.started
    fit = next((s for s in report.stages if s["stage"] == "fit"), {})
    steps = fit.get("steps_trained")
    trained = f"{steps} steps" if steps is not None else f"up to {args.steps} steps"
    tasks = ", ".join(markdown_code(t) for t in args.tasks)
    configs = ", ".join(markdown_code(c) for c in args.config)
    md = [
        "# lovmm quickstart report",
        "",
        (f"Two seen household tasks ({tasks}), {args.demos} household demos each (the robot's own view, map "
         f"navigation), {configs} trained "
         f"{trained} (cap {args.steps} steps or {args.train_minutes:.1f} min), {args.episodes} test episodes per task, "
         f"one household instruction; {report.threads} torch thread(s) per process. Total {total / 60:.1f} min."),
        "",
    ]
    for title, body in report.sections:
        md += [f"## {title}", "", body, ""]
    md += ["## Figures", ""]
    for file, caption in report.images:
        text = markdown_literal(caption)
        md += [f"![{text}]({file})", "", f"*{text}*", ""]
    md += ["## Stages", "", "| stage | seconds | details |", "|:---|---:|:---|"]
    for s in report.stages:
        details = "; ".join(f"{k.replace('_', ' ')}: {_detail(v)}" for k, v in s.items() if k not in ("stage", "seconds"))
        md.append(f"| {markdown_literal(s['stage'])} | {s['seconds']} | {markdown_literal(details)} |")
    commands = [ln for c in report.commands for ln in wrap_command(c).splitlines()]
    md += ["", "## Commands", "", *_fence(commands, "bash"), ""]
    text = "\n".join(md)
    atomic_write_bytes(report.out / "README.md", text.encode())
    atomic_write_bytes(report.out / "index.html", markdown_to_html(text, "lovmm quickstart report").encode())
    atomic_write_json(report.out / "summary.json", {"stages": report.stages, "commands": report.commands,
                                                     "images": [f for f, _ in report.images], "seconds": round(total, 1)})
    return report.out / "README.md"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``lovmm quickstart``."""
    p = argparse.ArgumentParser(prog="lovmm quickstart", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="runs/quickstart", help="report folder (default runs/quickstart)")
    p.add_argument("--minutes", type=float, default=10.0, help="the time the whole job aims at (sets the training cap)")
    p.add_argument("--tiny", action="store_true", help="smallest sizes of every stage (a test runs this)")
    p.add_argument("--tasks", default="A,F", help="two (or more) seen OVMM tasks, names or letters (default A,F: "
                   + ", ".join(DEFAULT_TASKS) + ")")
    p.add_argument("--demos", type=int, default=None, help="training demos per task (default 20; --tiny 2)")
    p.add_argument("--val-demos", type=int, default=None, help="validation demos per task (default 2; --tiny 1)")
    p.add_argument("--steps", type=int, default=None, help="training steps (default 1000; --tiny 10)")
    p.add_argument("--train-minutes", type=float, default=None, help="cap on training wall time (default: 50%% of --minutes)")
    p.add_argument("--episodes", type=int, default=None, help="test episodes per task (default 10; --tiny 1)")
    p.add_argument("--max-steps", type=int, default=None, help="cap on each episode's step budget (--tiny 2)")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--threads", type=int, default=None, help="torch threads per process (default: auto)")
    p.add_argument("--config", action="append", default=None, help="training config(s) (default configs/tiny.yaml)")
    p.add_argument("--fit-arg", action="append", default=[], help="extra lovmm fit argument (repeatable)")
    p.add_argument("--compare-untrained", dest="compare_untrained", action="store_true", default=None,
                   help="also evaluate the untrained model (default on; off with --tiny)")
    p.add_argument("--no-compare-untrained", dest="compare_untrained", action="store_false")
    p.add_argument("--instruction", default=None,
                   help="a household instruction for the OVMM stage (default: the --ovmm-task episode's own)")
    p.add_argument("--scene", default=None, help="household scene of --instruction (default: the task's)")
    p.add_argument("--ovmm-task", default=DEFAULT_OVMM_TASK, help=f"OVMM task of the household stage ({DEFAULT_OVMM_TASK})")
    p.add_argument("--ovmm-seed", type=int, default=0, help="test seed of the household episode (default 0)")
    p.add_argument("--ovmm-max-steps", type=int, default=None, help="cap on the household episode's steps (--tiny 1)")
    p.add_argument("--batch-size", type=int, default=8, help="training batch size")
    p.add_argument("--skip-ovmm", action="store_true", help="leave out the household instruction stage")
    p.add_argument("--embedder", default=None, metavar="NAME[:CKPT]",
                   help="the map's pixel embedder of demos, eval and run (default: the agent's; 'semantic' = ground truth)")
    p.add_argument("--no-extra-step", dest="extra_step", action="store_false", default=True,
                   help="leave out the paper's extra pick-and-place step after a cross-workspace place")
    p.add_argument("--no-progress", action="store_true")
    return p


def _defaults(args: argparse.Namespace) -> argparse.Namespace:
    tiny = args.tiny
    args.tasks = [t.strip() for t in args.tasks.split(",") if t.strip()]
    # 20 demos and 1000 steps: the household instruction of Task-F scored TSR > 0 on 7 of 10 test
    # seeds, against 4 of 10 with 10 demos and 600 steps (the same machine; see the README)
    args.demos = args.demos if args.demos is not None else (2 if tiny else 20)
    args.val_demos = args.val_demos if args.val_demos is not None else (1 if tiny else 2)
    args.steps = args.steps if args.steps is not None else (10 if tiny else 1000)
    args.episodes = args.episodes if args.episodes is not None else (1 if tiny else 10)
    args.max_steps = args.max_steps if args.max_steps is not None else (2 if tiny else None)
    args.ovmm_max_steps = args.ovmm_max_steps if args.ovmm_max_steps is not None else (1 if tiny else None)
    args.train_minutes = args.train_minutes if args.train_minutes is not None else args.minutes * 0.5
    args.config = args.config or ["configs/tiny.yaml"]
    if args.compare_untrained is None:
        args.compare_untrained = not tiny
    for name in ("demos", "steps", "episodes"):
        if getattr(args, name) < 1:
            raise EvalError(f"--{name} must be at least 1, got {getattr(args, name)}")
    return args


def run(args: argparse.Namespace) -> Path:
    """Every stage in order; the report folder."""
    from lovmm.eval.tasks import resolve_tasks, task_kind

    args = _defaults(args)
    args.tasks = resolve_tasks(",".join(args.tasks))
    for t in args.tasks:
        if task_kind(t) != "ovmm":
            raise EvalError(f"--tasks takes household (OVMM) tasks to train on; {t} is a tabletop task "
                            "(give its OVMM name or letter, e.g. A or F)")
    import torch

    from lovmm.threads import auto_threads

    threads = args.threads or auto_threads()
    torch.set_num_threads(threads)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = Report(out, threads=threads)
    say(f"torch threads per process: {threads}" + ("" if args.threads else " (auto: 1 when the CPU is already busy)"))
    n_stages = 5 if args.skip_ovmm else 6
    say(f"1/{n_stages} demonstrations: {args.demos} train + {args.val_demos} val per task of {', '.join(args.tasks)}")
    demos = stage_demos(args, report)
    say(f"2/{n_stages} training {', '.join(args.config)} for {args.steps} steps (log: {out / 'logs' / 'fit.log'})")
    ckpt = stage_fit(args, demos, report)
    say(f"3/{n_stages} evaluating {ckpt.name} on {args.episodes} test episode(s) per task")
    results = stage_eval(args, ckpt, report)
    say("   mean TSR: " + ", ".join(f"{k} {v:.2f}" for k, v in results.items()))
    say(f"4/{n_stages} affordance figure and episode strip")
    stage_figures(args, ckpt, report)
    if not args.skip_ovmm:
        say(f"5/{n_stages} household instruction ({args.instruction or args.ovmm_task + ', its own instruction'})")
        res = stage_ovmm(args, ckpt, report)
        say(f"   OVMM TSR {float(res['tsr']):.2f}")
    say(f"{n_stages}/{n_stages} writing the report")
    write_report(report, args)
    return out


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``lovmm quickstart`` (argv without the verb)."""
    args = build_parser().parse_args(argv)

    def quickstart(args: argparse.Namespace) -> int:
        out = run(args)
        print(f"lovmm quickstart: report written to {out.resolve()}")
        print(str((out / "README.md").resolve()))
        return 0

    # bad input of any stage is one line: a LovmmError (the household stage's are those of
    # `lovmm run`), a missing file, or a ValueError of a stage's argument checks
    return exit_on_user_error(quickstart, args, "lovmm quickstart", also=(ValueError, FileNotFoundError))


if __name__ == "__main__":
    sys.exit(main())
