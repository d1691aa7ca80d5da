"""Experiment and method configs: reading, checking, ``--tiny`` and ``--set`` overrides.

An experiment config (``configs/experiments/*.yaml``) says what to train, how long, how to choose
each run's checkpoint, what to test it on and which goals to check. A method config
(``configs/methods/*.yaml``) says what a method is: its training configs and its display name.
Every error is one line naming the key and what would be right.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lovmm.errors import LovmmError

REPO = Path(__file__).resolve().parents[4]
SEEN, UNSEEN = "ABCDEFGH", "IJKLMNOP"
TOP_KEYS = {"name", "title", "out", "demos", "fit", "select", "methods", "untrained", "reference", "variants",
            "test", "goals", "tiny", "unseen", "parallel", "backend", "threads", "borrow"}
BORROW_KEYS = {"experiment", "out", "n", "sets"}
# what a borrowed column must share with the experiment that borrows it (the protocol of its runs)
BORROW_SAME = ("budget_minutes", "seen", "val_demos", "batch_size", "select_episodes", "select_by", "embedder",
               "extra_step", "data_config")

# the evaluation sets a config may name, with the paper table each is in the Table I benchmark
# (another experiment that reuses a set does not reuse its table number) and its title
KNOWN_SETS: dict[str, dict[str, Any]] = {
    "seen": {"table": "Table I", "title": "seen OVMM tasks A-H (household, map navigation, the robot's own view)",
             "tasks": "seen"},
    "unseen": {"table": "Table II", "title": "unseen OVMM tasks I-P (household, map navigation, the robot's own view)",
               "tasks": "unseen"},
    "tabletop": {"table": "Table IV", "title": "tabletop versions of the unseen tasks I-P", "tasks": "tabletop:unseen"},
    "tabletop-seen": {"table": "", "title": "tabletop versions of the seen tasks A-H", "tasks": "tabletop:seen"},
    "unseen-fnr": {"table": "", "title": ("unseen OVMM tasks I-P with fixed navigation routes (FNR: the scene's annotated "
                                          "standing poses in the task's order) instead of the map, the robot's own view"),
                   "tasks": "unseen", "nav": "fnr"},
    "seen-no-extra": {"table": "", "title": ("seen OVMM tasks A-H without the extra pick-and-place step (the same "
                                             "checkpoints and test episodes; the demonstrations hold the step)"),
                      "tasks": "seen", "extra_step": False},
}
SET_KEYS = {"episodes", "n", "episodes_by_n", "methods", "table", "title", "tasks", "nav", "extra_step"}
TABLE6_TITLE = ("Table VI", "unseen OVMM tasks I-P, FNR (fixed navigation routes) against LOVMM with the vision-language map")


class ExperimentConfigError(LovmmError, ValueError):
    """An experiment or method config that is missing, malformed or names something that does not exist."""


@dataclass
class Method:
    name: str
    label: str
    configs: list[str]  # repository-relative training configs, merged in order
    seeds: list[int]
    n: list[int] | None = None  # the demo counts it trains on (None: every one of demos.train)


@dataclass
class EvalSet:
    name: str
    tasks: str  # ``lovmm eval --tasks``
    episodes: int
    title: str
    table: str = ""
    nav: str = "map"
    extra_step: bool = True
    n: list[int] | None = None  # the demo counts whose trained models it tests (None: all; untrained always)
    episodes_by_n: dict[int, int] = field(default_factory=dict)  # test episodes of the models of an n
    methods: list[str] | None = None  # the trained methods it tests (None: all; untrained always)

    def episodes_of(self, n: int) -> int:
        """Test episodes per task of a model trained on ``n`` demos (0: untrained, ``episodes``)."""
        return self.episodes_by_n.get(int(n), self.episodes)


@dataclass
class Borrow:
    """Runs of another experiment that this one reports as its own rows without training or testing them
    (e.g. the paper grid's n = 10 column from Table I v4): the methods both experiments have, at the
    demo counts ``n``, with their evaluation sets mapped (``sets``: this set -> that one's)."""

    experiment: Experiment
    n: list[int]
    sets: dict[str, str]
    methods: list[str]


@dataclass
class Experiment:
    name: str
    title: str
    out: Path
    seen: str
    unseen: str
    demos: list[int]  # household training demos per seen task; several = the demo-count grid
    val_demos: int
    embedder: str | None
    data_config: str
    budget_minutes: float
    wall_cap: float
    ckpt_every: int
    batch_size: int
    max_steps: int
    expected_steps: int
    fit_args: list[str]
    logger: str | None
    select_episodes: int
    select_by: str  # "episodes" (validation TSR) or "val_loss"
    methods: dict[str, Method]
    untrained: str | None  # the untrained model's spec (``untrained:CONFIG``), or None
    reference: str
    variants: list[str]
    test_last: bool
    extra_step: bool
    sets: dict[str, EvalSet]
    goals: list[dict[str, Any]]
    parallel: int | None
    backend: str
    threads: int
    source: Path
    resolved: dict[str, Any] = field(default_factory=dict)
    borrow: list[Borrow] = field(default_factory=list)

    def borrowed(self, method: str, n: int) -> Borrow | None:
        """The borrow that supplies ``method`` at ``n`` (None: this experiment trains it)."""
        return next((b for b in self.borrow if n in b.n and method in b.methods), None)

    @property
    def root(self) -> Path:
        """The output folder, absolute (a relative ``out`` is under the repository, where the jobs run)."""
        return self.out if self.out.is_absolute() else REPO / self.out

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.resolved, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _yaml(path: Path, what: str) -> dict[str, Any]:
    import yaml

    if not path.is_file():
        raise ExperimentConfigError(f"{what} {path} does not exist; see configs/experiments/ and configs/methods/")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ExperimentConfigError(f"{what} {path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ExperimentConfigError(f"{what} {path} must be a mapping, got {type(data).__name__}")
    return data


def _known_keys(raw: dict[str, Any], known: set[str], where: str) -> dict[str, Any]:
    """``raw``, after checking it has no key outside ``known`` (one error line naming them)."""
    unknown = set(raw) - known
    if unknown:
        raise ExperimentConfigError(f"{where}: unknown key(s) {', '.join(sorted(unknown))}; known: {', '.join(sorted(known))}")
    return raw


def merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    """``over`` merged into ``base`` (mappings key by key, anything else replaced)."""
    out = dict(base)
    for k, v in over.items():
        out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def apply_sets(cfg: dict[str, Any], items: list[str]) -> dict[str, Any]:
    """``--set fit.budget_minutes=5`` overrides (dotted keys, YAML values)."""
    import yaml

    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ExperimentConfigError(f"--set takes KEY=VALUE with a dotted key (e.g. fit.budget_minutes=5), got {item!r}")
        node: Any = {}
        parsed = yaml.safe_load(value) if value.strip() else None
        parts = key.strip().split(".")
        node = parsed
        for part in reversed(parts):
            node = {part: node}
        cfg = merge(cfg, node)
    return cfg


def repo_path(p: str) -> str:
    """A config path as given (relative to the repository, where the jobs run) after checking it exists."""
    path = Path(p)
    if not (path if path.is_absolute() else REPO / path).is_file():
        raise ExperimentConfigError(f"config {p} does not exist (paths are relative to the repository {REPO})")
    return p


def load_method(name: str, spec: dict[str, Any], where: str) -> Method:
    """A method from ``configs/methods/<name>.yaml`` (or ``spec['config']``), with ``spec``'s seeds."""
    if not isinstance(spec, dict):
        raise ExperimentConfigError(f"{where}: methods.{name} must be a mapping such as {{seeds: [0, 1]}}")
    file = Path(spec.get("config", f"configs/methods/{name}.yaml"))
    data = _yaml(file if file.is_absolute() else REPO / file, f"method config of {name!r}")
    configs = data.get("configs")
    if not isinstance(configs, list) or not configs:
        raise ExperimentConfigError(f"method config {file} needs 'configs', a list of training configs")
    seeds = spec.get("seeds", [0, 1])
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise ExperimentConfigError(f"{where}: methods.{name}.seeds must be a list of training seeds >= 0, got {seeds!r}")
    n = spec.get("n")
    if n is not None and (not isinstance(n, list) or not n or not all(isinstance(x, int) and x >= 1 for x in n)):
        raise ExperimentConfigError(f"{where}: methods.{name}.n must be a list of demo counts of demos.train, got {n!r}")
    _known_keys(spec, {"seeds", "config", "n"}, f"{where}: methods.{name}")
    return Method(name=name, label=str(data.get("label", name)), configs=[repo_path(c) for c in configs],
                  seeds=[int(s) for s in seeds], n=None if n is None else [int(x) for x in n])


def _letters(value: Any, key: str, where: str) -> str:
    letters = str(value or "").upper().replace(",", "").replace(" ", "")
    if any(x not in SEEN + UNSEEN for x in letters):
        raise ExperimentConfigError(f"{where}: {key} takes paper task letters A-P, got {value!r}")
    return letters


def load_experiment(path: str | Path, tiny: bool = False, sets: list[str] | None = None,
                    out: str | None = None) -> Experiment:
    """Read, override (``tiny``: the config's ``tiny`` block; ``sets``: ``--set`` items) and check a config."""
    path = Path(path)
    raw = _known_keys(_yaml(path, "experiment config"), TOP_KEYS, f"experiment config {path}")
    cfg = {k: v for k, v in raw.items() if k != "tiny"}
    if tiny:
        if not isinstance(raw.get("tiny"), dict):
            raise ExperimentConfigError(f"experiment config {path} has no 'tiny' block for --tiny")
        cfg = merge(cfg, raw["tiny"])
    cfg = apply_sets(cfg, sets or [])
    where = f"experiment config {path}"
    demos, fit, sel, test = (cfg.get(k) or {} for k in ("demos", "fit", "select", "test"))
    for key, block in (("demos", demos), ("fit", fit), ("select", sel), ("test", test)):
        if not isinstance(block, dict):
            raise ExperimentConfigError(f"{where}: '{key}' must be a mapping")
    n = demos.get("train", 10)
    n_list = [int(x) for x in (n if isinstance(n, list) else [n])]
    if not n_list or any(x < 1 for x in n_list):
        raise ExperimentConfigError(f"{where}: demos.train is a number (or list) of demos per task >= 1, got {n!r}")
    methods_raw = cfg.get("methods") or {}
    if not isinstance(methods_raw, dict) or not methods_raw:
        raise ExperimentConfigError(f"{where}: 'methods' must map method names to {{seeds: [...]}}")
    # a method set to null by an override (``--tiny``, ``--set methods.X=null``) is left out
    methods = {name: load_method(name, spec, where) for name, spec in methods_raw.items() if spec is not None}
    if not methods:
        raise ExperimentConfigError(f"{where}: every method is switched off")
    for m in methods.values():
        if m.n is not None and set(m.n) - set(n_list):
            raise ExperimentConfigError(f"{where}: methods.{m.name}.n names {sorted(set(m.n) - set(n_list))}, "
                                        f"not in demos.train {n_list}")
    reference = str(cfg.get("reference", next(iter(methods))))
    variants = [str(v) for v in (cfg.get("variants") or [])]
    for m in (reference, *variants):
        if m not in methods:
            raise ExperimentConfigError(f"{where}: reference/variants name {m!r}, not one of methods ({', '.join(methods)})")
    budget = float(fit.get("budget_minutes", 10))
    if not 0 < budget <= 60:
        raise ExperimentConfigError(f"{where}: fit.budget_minutes must be in (0, 60], got {budget}")
    select_by = str(sel.get("by", "episodes"))
    if select_by not in ("episodes", "val_loss"):
        raise ExperimentConfigError(f"{where}: select.by is 'episodes' (validation TSR) or 'val_loss', got {select_by!r}")
    seen = _letters(demos.get("tasks", SEEN), "demos.tasks", where)
    unseen = _letters(cfg.get("unseen", UNSEEN), "unseen", where)
    sets_raw = test.get("sets") or {}
    if not isinstance(sets_raw, dict) or not sets_raw:
        raise ExperimentConfigError(f"{where}: test.sets must map set names to {{episodes: N}}")
    eval_sets: dict[str, EvalSet] = {}
    for name, spec in sets_raw.items():
        if spec is None:
            continue  # a set switched off by an override (``--set test.sets.unseen=null``)
        if name not in KNOWN_SETS:
            raise ExperimentConfigError(f"{where}: test.sets.{name} is not a set; known: {', '.join(KNOWN_SETS)}")
        spec = merge(KNOWN_SETS[name], spec if isinstance(spec, dict) else {"episodes": spec})
        episodes = int(spec.get("episodes", test.get("episodes", 50)))
        if episodes < 1:
            raise ExperimentConfigError(f"{where}: test.sets.{name}.episodes must be >= 1, got {episodes}")
        set_n, by_n = spec.get("n"), spec.get("episodes_by_n") or {}
        if set_n is not None and (not isinstance(set_n, list) or not set_n or set(set_n) - set(n_list)):
            raise ExperimentConfigError(f"{where}: test.sets.{name}.n must be a list of demo counts of demos.train "
                                        f"{n_list}, got {set_n!r}")
        if not isinstance(by_n, dict) or set(by_n) - set(n_list) or not all(int(v) >= 1 for v in by_n.values()):
            raise ExperimentConfigError(f"{where}: test.sets.{name}.episodes_by_n maps demo counts of demos.train "
                                        f"{n_list} to episodes >= 1, got {by_n!r}")
        set_methods = spec.get("methods")
        if set_methods is not None and (not isinstance(set_methods, list) or not set_methods
                                        or set(set_methods) - set(methods_raw)):  # (a switched-off one: no row)
            raise ExperimentConfigError(f"{where}: test.sets.{name}.methods must be a list of methods "
                                        f"({', '.join(methods)}), got {set_methods!r}")
        _known_keys(spec, SET_KEYS, f"{where}: test.sets.{name}")
        eval_sets[name] = EvalSet(name=name, tasks=str(spec["tasks"]), episodes=episodes, title=str(spec["title"]),
                                  table=str(spec.get("table", "")), nav=str(spec.get("nav", "map")),
                                  extra_step=bool(spec.get("extra_step", True)),
                                  n=None if set_n is None else [int(x) for x in set_n],
                                  episodes_by_n={int(k): int(v) for k, v in by_n.items()},
                                  methods=None if set_methods is None else [str(m) for m in set_methods])
    untrained = cfg.get("untrained", True)
    untrained_spec = None
    if untrained:
        base = str(untrained) if isinstance(untrained, str) else methods[reference].configs[0]
        untrained_spec = "untrained:" + repo_path(base)
    goals = cfg.get("goals") or []
    if not isinstance(goals, list) or not all(isinstance(g, dict) and "name" in g for g in goals):
        raise ExperimentConfigError(f"{where}: goals is a list of mappings, each with a 'name'")
    fit_args = fit.get("args") or []
    if not isinstance(fit_args, list):
        raise ExperimentConfigError(f"{where}: fit.args must be a list of lovmm fit arguments")
    logger = fit.get("logger", "configs/trainer/tensorboard.yaml")
    backend = str(cfg.get("backend", "local"))
    # (a method's n only when it has one: the digests of configs written before it are unchanged)
    resolved = {"config": cfg, "methods": {k: {f: v for f, v in vars(m).items() if f != "n" or v is not None}
                                           for k, m in methods.items()}}
    exp = Experiment(
        name=str(cfg.get("name", path.stem)), title=str(cfg.get("title", cfg.get("name", path.stem))),
        out=Path(out or cfg.get("out") or f"runs/experiments/{path.stem}"),
        seen=seen, unseen=unseen, demos=n_list, val_demos=int(demos.get("val", 2)),
        embedder=demos.get("embedder"), data_config=repo_path(str(demos.get("data_config", "configs/data/demos_household.yaml"))),
        budget_minutes=budget, wall_cap=float(fit.get("wall_cap", 3.0)), ckpt_every=int(fit.get("ckpt_every", 1000)),
        batch_size=int(fit.get("batch_size", 8)), max_steps=int(fit.get("max_steps", 1_000_000)),
        expected_steps=int(fit.get("expected_steps", 6000)), fit_args=[str(a) for a in fit_args],
        logger=None if logger is None else repo_path(str(logger)),
        select_episodes=int(sel.get("episodes", 10)), select_by=select_by, methods=methods,
        untrained=untrained_spec, reference=reference, variants=variants, test_last=bool(test.get("test_last", True)),
        extra_step=bool(test.get("extra_step", True)), sets=eval_sets, goals=goals,
        parallel=None if cfg.get("parallel") is None else int(cfg["parallel"]), backend=backend,
        threads=int(cfg.get("threads", 1)), source=path, resolved=resolved,
    )
    base = _relocated_repo(cfg.get("out") or f"runs/experiments/{path.stem}", out)
    exp.borrow = [load_borrow(exp, spec, f"{where}: borrow[{i}]", base)
                  for i, spec in enumerate(_borrow_list(cfg, where))]
    return exp


def _relocated_repo(config_out: str, given: str | None) -> Path:
    """Where this experiment's relative outputs live: the repository, or, when ``--out`` moved its
    ``runs/experiments/NAME`` to ``/elsewhere/runs/experiments/NAME``, ``/elsewhere`` (a borrowed
    experiment's relative ``out`` is looked up there too: runs made from a frozen worktree stay findable)."""
    if given is None or Path(config_out).is_absolute():
        return REPO
    g, c = Path(given).resolve().parts, Path(config_out).parts
    return Path(*g[:-len(c)]) if len(g) > len(c) and tuple(g[-len(c):]) == tuple(c) else REPO


def _borrow_list(cfg: dict[str, Any], where: str) -> list[Any]:
    raw = cfg.get("borrow") or []
    if not isinstance(raw, list):
        raise ExperimentConfigError(f"{where}: borrow is a list of {{experiment: CONFIG, n: [10], sets: {{seen: seen}}}}")
    return raw


def load_borrow(exp: Experiment, spec: Any, where: str, base: Path = REPO) -> Borrow:
    """One ``borrow`` entry, checked: the other experiment's runs at these n must have been trained,
    chosen and tested as this one's would be (same budget, tasks, demos, selection, episodes)."""
    if not isinstance(spec, dict) or "experiment" not in spec:
        raise ExperimentConfigError(f"{where} must be a mapping with 'experiment' (a config path), 'n' and 'sets'")
    _known_keys(spec, BORROW_KEYS, where)
    file = Path(str(spec["experiment"]))
    file = file if file.is_absolute() else REPO / file
    if file.resolve() == Path(exp.source).resolve():
        raise ExperimentConfigError(f"{where}: an experiment cannot borrow from itself")
    other = load_experiment(file, out=spec.get("out"))
    if not other.out.is_absolute():
        other.out = base / other.out
    if other.borrow:
        raise ExperimentConfigError(f"{where}: {spec['experiment']} borrows runs itself; borrow from the experiment that ran them")
    ns = spec.get("n")
    ns = [ns] if isinstance(ns, int) else ns
    if not isinstance(ns, list) or not ns or not all(isinstance(x, int) for x in ns):
        raise ExperimentConfigError(f"{where}: n is a list of demo counts, got {spec.get('n')!r}")
    for x in ns:
        if x not in exp.demos or x not in other.demos:
            raise ExperimentConfigError(f"{where}: n = {x} must be in demos.train of both experiments "
                                        f"(here {exp.demos}, there {other.demos})")
    for key in BORROW_SAME:
        if getattr(exp, key) != getattr(other, key):
            raise ExperimentConfigError(f"{where}: {key} differs ({getattr(exp, key)!r} here, {getattr(other, key)!r} in "
                                        f"{spec['experiment']}); a borrowed column needs the same protocol")
    sets = spec.get("sets") or {}
    if not isinstance(sets, dict) or not sets:
        raise ExperimentConfigError(f"{where}: sets maps this experiment's sets to the other's, e.g. {{seen: seen}}")
    for mine, theirs in sets.items():
        if mine not in exp.sets or theirs not in other.sets:
            raise ExperimentConfigError(f"{where}: sets.{mine}: {theirs} needs set {mine!r} here and {theirs!r} there")
        a, b = exp.sets[mine], other.sets[theirs]
        for x in ns:
            if (a.tasks, a.nav, a.extra_step, a.episodes_of(x)) != (b.tasks, b.nav, b.extra_step, b.episodes_of(x)):
                raise ExperimentConfigError(
                    f"{where}: sets.{mine} and {spec['experiment']}'s {theirs} test n = {x} differently (tasks, "
                    f"navigation, extra step, episodes: {(a.tasks, a.nav, a.extra_step, a.episodes_of(x))} against "
                    f"{(b.tasks, b.nav, b.extra_step, b.episodes_of(x))})")
    methods = [m for m in exp.methods if m in other.methods]
    for m in methods:
        if exp.methods[m].configs != other.methods[m].configs:
            raise ExperimentConfigError(f"{where}: method {m} trains on {exp.methods[m].configs} here and "
                                        f"{other.methods[m].configs} in {spec['experiment']}")
    if not methods:
        raise ExperimentConfigError(f"{where}: {spec['experiment']} has none of this experiment's methods")
    return Borrow(experiment=other, n=[int(x) for x in ns], sets={str(k): str(v) for k, v in sets.items()},
                  methods=methods)


STUDY_KEYS = {"study", "args", "tiny_args", "title"}


def is_study(path: str | Path) -> bool:
    """Whether a config is a study (``study: NAME``) rather than a train-and-test experiment."""
    path = Path(path)
    return path.is_file() and "study" in _yaml(path, "experiment config")


def load_study(path: str | Path, tiny: bool = False) -> dict[str, Any]:
    """A study config: ``{study: NAME, args: [...], tiny_args: [...]}`` (``lovmm.eval.studies.NAME``)."""
    import importlib.util

    path = Path(path)
    raw = _known_keys(_yaml(path, "experiment config"), STUDY_KEYS, f"study config {path}")
    name = str(raw["study"])
    if not name.isidentifier() or importlib.util.find_spec(f"lovmm.eval.studies.{name}") is None:
        raise ExperimentConfigError(f"study config {path}: no study {name!r} in lovmm.eval.studies")
    args = raw.get("tiny_args" if tiny and "tiny_args" in raw else "args") or []
    if tiny and "tiny_args" not in raw:
        raise ExperimentConfigError(f"study config {path} has no 'tiny_args' for --tiny")
    if not isinstance(args, list):
        raise ExperimentConfigError(f"study config {path}: args must be a list of the study's arguments")
    return {"study": name, "args": [str(a) for a in args], "title": raw.get("title", name)}
