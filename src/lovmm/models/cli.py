"""``lovmm fit | validate | test | predict``: LightningCLI over ``LOVMMModule`` and any DataModule.

Usage::

    lovmm fit --config configs/tiny.yaml --trainer.max_steps=200
    lovmm fit --config configs/tiny.yaml --config configs/ablations/no_bottleneck.yaml
    lovmm fit --config configs/lovmm.yaml --config configs/data/demos_seen.yaml --trainer.devices=2 --trainer.strategy=ddp
    lovmm validate --config configs/tiny.yaml --ckpt_path runs/tiny/version_0/checkpoints/last.ckpt
    lovmm fit --config configs/tiny.yaml --print_config

The model is ``lovmm.models.LOVMMModule`` (its ``model:`` section holds the plugin specs as plain
dicts) unless the config's ``model:`` names another LightningModule by ``class_path``
(``configs/perception/lseg_tiny.yaml``: the pixel embedder); the data is any LightningDataModule
given by ``data: {class_path, init_args}``.

Config files are merged in order by :func:`lovmm.config.merge_configs` (OmegaConf) before
LightningCLI sees them, so an override file only states what it changes
(``model: {stream: {spatial: {bottleneck: false}}}``) even inside the dict-valued model arguments,
where jsonargparse alone would replace the whole dict; a mapping whose ``class_path`` or plugin
``name`` changes is replaced, not merged; ``${...}`` interpolations are resolved over the merged
config. ``--model.stream.spatial.bottleneck=false`` style overrides into those dicts, and ``--model.image_shape``
(which the demo configs follow), are folded in the same way (values read as YAML).

Where things go: ``--trainer.default_root_dir=D`` (default ``runs``) holds the logs and
checkpoints: a CSVLogger writes ``D/<config names>/version_N`` (metrics, the full config saved by
SaveConfigCallback, ``checkpoints/``); a logger a config selects without a ``save_dir``
(``configs/trainer/tensorboard.yaml``, ``configs/trainer/wandb.yaml``; wandb stays offline unless
``WANDB_MODE`` says otherwise) gets ``D`` as its ``save_dir``. A ``checkpoint`` ModelCheckpoint
keeps the best ``val/loss`` and the last one; ``seed_everything: 0``.
``--ckpt_path`` resumes (fit) or evaluates (validate/test/predict); the checkpoint's model
hyper-parameters are used when the command gives no model settings, and a checkpoint whose
hyper-parameters differ from the ones given is refused with one line naming the differences.

Bad input (an unknown config key, an unknown plugin name, a checkpoint of another
architecture, a missing demo file) ends with one ``lovmm <verb>: error: ...`` line on stderr
and exit status 2; ``LOVMM_DEBUG=1`` shows the traceback instead.
"""

from __future__ import annotations

import inspect
import logging
import os
import sys
import tempfile
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NamedTuple

import torch
import yaml

from lovmm.config import ConfigError, load_yaml_config, merge_configs
from lovmm.errors import exit_on_user_error

VERBS = ("fit", "validate", "test", "predict")
CONFIG_FLAGS = ("--config", "-c")

log = logging.getLogger(__name__)


def _dict_params() -> set[str]:
    """LOVMMModule arguments typed as dicts (plugin specs): the ones a deep merge reaches into."""
    from lovmm.models.modules import LOVMMModule

    out = set()
    for name, p in inspect.signature(LOVMMModule.__init__).parameters.items():
        ann = p.annotation if isinstance(p.annotation, str) else getattr(p.annotation, "__name__", str(p.annotation))
        if "dict" in str(ann).lower() or "mapping" in str(ann).lower():
            out.add(name)
    return out


class PreparedArgs(NamedTuple):
    """What :func:`prepare_argv` makes of a command line."""

    argv: list[str]  # the verb, the merged config file (where the first --config was) and the other arguments
    names: list[str]  # stems of the config files, in order (the run name)
    model_given: bool  # whether any model setting was given
    root_dir: str  # trainer.default_root_dir as the command gives it (DEFAULT_ROOT_DIR if it does not)


DEFAULT_ROOT_DIR = "runs"
_ROOT_FLAG = "--trainer.default_root_dir"


def _flag_value(rest: list[str], i: int, flag: str, eq: str, value: str) -> tuple[str, int]:
    """The value of ``--flag=value`` or ``--flag value`` at ``rest[i]`` and the index after it."""
    if eq:
        return value, i + 1
    if i + 1 >= len(rest):
        raise ConfigError(f"{flag} needs a value")
    return rest[i + 1], i + 2


def _inline_config(value: str) -> bool:
    return value.strip().startswith(("{", "model:", "data:", "trainer:")) or "\n" in value


def prepare_argv(argv: list[str], workdir: str) -> PreparedArgs:
    """Merge the ``--config`` files (and dotted overrides into dict arguments) into one file.

    The merge is :func:`lovmm.config.merge_configs` (OmegaConf; ``${...}`` resolved), in the
    order the command gives them; the merged file is given once, where the first ``--config`` was.
    """
    verb, rest = argv[0], argv[1:]
    dict_params = _dict_params()
    items: list[Any] = []
    names: list[str] = []
    out: list[str] = []
    insert_at: int | None = None
    model_given = False
    trainer_precision_given = False
    root_dir: str | None = None
    i = 0
    while i < len(rest):
        arg = rest[i]
        flag, eq, value = arg.partition("=")
        parts = flag[2:].split(".") if flag.startswith("--") else []
        if flag in CONFIG_FLAGS:
            value, i = _flag_value(rest, i, flag, eq, value)
            if Path(value).is_file():
                cfg = load_yaml_config(value)
                names.append(Path(value).stem)
            elif _inline_config(value):
                try:
                    cfg = yaml.safe_load(value)
                except yaml.YAMLError as exc:
                    raise ConfigError(f"inline config {value!r} is not valid YAML: {' '.join(str(exc).split())}") from None
                if not isinstance(cfg, Mapping):
                    raise ConfigError(f"inline config {value!r} must be a mapping (model:, data:, trainer:, ...)")
            else:
                raise ConfigError(f"config file {value} does not exist")
            model_given |= "model" in cfg
            items.append(cfg)
            insert_at = len(out) if insert_at is None else insert_at
            continue
        if flag == "--trainer.precision":
            value, i = _flag_value(rest, i, flag, eq, value)
            if value == "auto":  # Lightning knows no "auto": resolved below like the model's own
                items.append({"trainer": {"precision": "auto"}})
                insert_at = len(out) if insert_at is None else insert_at
            else:
                trainer_precision_given = True
                out.append(f"{flag}={value}")
            continue
        if parts[:1] == ["model"] and (
            (len(parts) >= 3 and parts[1] in dict_params) or parts[1:] in (["image_shape"], ["precision"])
        ):
            # into a dict argument (jsonargparse would replace the whole dict), the image_shape
            # that data configs follow through ${oc.select:model.image_shape,null}, or the
            # precision the trainer's follows (resolve_training_precision)
            value, i = _flag_value(rest, i, flag, eq, value)
            try:
                node: Any = value if parts[1:] == ["precision"] else yaml.safe_load(value)
            except yaml.YAMLError:
                node = value
            for key in reversed(parts):
                node = {key: node}
            items.append(node)
            model_given = True
            insert_at = len(out) if insert_at is None else insert_at
            continue
        if flag == _ROOT_FLAG:
            root_dir, _ = _flag_value(rest, i, flag, eq, value)
        model_given |= flag.startswith("--model.")
        out.append(arg)
        i += 1
    flags = {a.partition("=")[0] for a in out}
    if "--ckpt_path" in flags and "--weights_only" not in flags:
        # Checkpoints are read without unpickling arbitrary objects unless the user opts out.
        out.append("--weights_only=true")
    merged = merge_configs(items)
    if resolve_training_precision(merged, given_on_command_line=trainer_precision_given) is not None:
        insert_at = len(out) if insert_at is None else insert_at
    trainer = merged.get("trainer") if isinstance(merged.get("trainer"), Mapping) else {}
    if root_dir is None:
        root_dir = str(trainer.get("default_root_dir") or DEFAULT_ROOT_DIR)
    loggers = trainer.get("logger")
    for logger in loggers if isinstance(loggers, list) else [loggers]:
        if isinstance(logger, dict) and "class_path" in logger:
            # a logger selected without a save_dir writes under default_root_dir, too
            init_args = logger.get("init_args")
            if not isinstance(init_args, dict):
                init_args = logger["init_args"] = {}
            init_args.setdefault("save_dir", root_dir)
    if insert_at is not None:
        path = Path(workdir) / "config.yaml"
        path.write_text(yaml.safe_dump(merged, sort_keys=False))
        out[insert_at:insert_at] = ["--config", str(path)]
    return PreparedArgs([verb] + out, names, model_given, root_dir)


def resolve_training_precision(merged: dict[str, Any], given_on_command_line: bool = False) -> str | None:
    """Set ``trainer.precision`` from the model's ``precision`` (``"auto"`` resolved), in place.

    The trainer's own setting wins (``configs/trainer/gpu.yaml``, ``--trainer.precision=...``),
    except that ``trainer.precision: auto`` is resolved too. ``"auto"`` means bf16-mixed on a CPU
    with AMX-BF16 and float32 otherwise (:mod:`lovmm.models.precision`); the choice is logged.
    Returns the precision set, or None when nothing was changed.
    """
    from lovmm.models.precision import resolve_precision

    trainer = merged.get("trainer")
    if trainer is not None and not isinstance(trainer, dict):
        return None
    trainer = trainer if trainer is not None else {}
    model = merged.get("model") if isinstance(merged.get("model"), Mapping) else {}
    model = model.get("init_args", model) if isinstance(model.get("init_args", model), Mapping) else model
    wanted = trainer.get("precision")
    if given_on_command_line or (wanted is not None and str(wanted) != "auto"):
        return None
    if wanted is None:
        wanted = model.get("precision")
        if wanted is None or str(wanted) == "32":
            return None
    accelerator = str(trainer.get("accelerator", "auto"))
    device = "cpu" if accelerator == "cpu" or (accelerator == "auto" and not torch.cuda.is_available()) else "gpu"
    chosen = resolve_precision(str(wanted), device, "training precision")
    trainer["precision"] = "32-true" if chosen == "32" else chosen
    merged["trainer"] = trainer
    log.info("trainer.precision = %s (from precision %s)", trainer["precision"], wanted)
    return trainer["precision"]


# --- LightningCLI ----------------------------------------------------------------------------


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, Mapping):
        out: dict[str, Any] = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
        return out
    if isinstance(d, (list, tuple)):
        return {prefix: [_flatten(v) if isinstance(v, Mapping) else v for v in d]}
    return {prefix: d}


def _plain(value: Any) -> Any:
    """Namespaces, tuples and the like as plain dicts and lists (for comparing configs)."""
    if hasattr(value, "as_dict"):
        value = value.as_dict()
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


# model arguments that change how it computes, not which weights it has (a checkpoint trained in
# another precision is still this architecture)
NOT_ARCHITECTURE = ("precision",)


def _module_defaults() -> dict[str, Any]:
    """LOVMMModule's argument defaults: what a checkpoint written before an argument existed used."""
    from lovmm.models.modules import LOVMMModule

    return {
        name: p.default
        for name, p in inspect.signature(LOVMMModule.__init__).parameters.items()
        if p.default is not inspect.Parameter.empty and not isinstance(p.default, (dict, list, tuple))
    }


def _build_cli_class():
    from lightning.pytorch.cli import LightningArgumentParser, LightningCLI

    from lovmm.models.callbacks import FinalLastCheckpoint

    class LovmmCLI(LightningCLI):
        """LightningCLI with lovmm's checkpoint defaults and checkpoint/config consistency checks."""

        model_given = False

        def add_arguments_to_parser(self, parser: LightningArgumentParser) -> None:
            # last.ckpt is the state training ended in, also when max_time or CpuTimeBudget stopped it
            parser.add_lightning_class_args(FinalLastCheckpoint, "checkpoint")
            parser.set_defaults(
                {
                    "checkpoint.monitor": "val/loss",
                    "checkpoint.mode": "min",
                    "checkpoint.save_last": True,
                    "checkpoint.save_top_k": 1,
                    "checkpoint.filename": "best-{step}",
                    "checkpoint.auto_insert_metric_name": False,
                }
            )
            parser.add_argument(
                "--method", type=str | None, default=None,
                help="the method this run is (e.g. cliport); stored with the resolved config in every checkpoint",
            )

        def before_fit(self) -> None:
            # every checkpoint says which method it is and the config that made it (lovmm.models.checkpoints)
            from lovmm.models.callbacks import RunIdentity

            cfg = self.config[self.subcommand]
            text = self._parser(self.subcommand).dump(cfg, skip_none=False)
            self.trainer.callbacks.append(RunIdentity(cfg.get("method"), text))

        def _parse_ckpt_path(self) -> None:
            sub = self.config.get("subcommand")
            if not sub:
                return
            ckpt_path = self.config[sub].get("ckpt_path")
            if not ckpt_path:
                return
            if ckpt_path not in ("last", "best", "hpc", "registry") and not Path(ckpt_path).is_file():
                raise ConfigError(f"checkpoint {ckpt_path} does not exist; give the path of a .ckpt a `lovmm fit` wrote")
            if not Path(ckpt_path).is_file():
                return
            try:
                ckpt = torch.load(ckpt_path, weights_only=True, map_location="cpu")
            except Exception as exc:  # noqa: BLE001 - unreadable file: one line
                raise ConfigError(
                    f"cannot read checkpoint {ckpt_path} ({type(exc).__name__}); it must be a checkpoint `lovmm fit` saved"
                ) from None
            if not isinstance(ckpt, dict) or "state_dict" not in ckpt:
                raise ConfigError(f"{ckpt_path} is not a Lightning checkpoint (it has no 'state_dict')")
            hparams = {k: v for k, v in (ckpt.get("hyper_parameters") or {}).items() if not k.startswith("_")}
            if not hparams:
                return  # the state-dict comparison at load time decides
            current = _plain(self.config[sub].model)
            if isinstance(current, dict) and "class_path" in current:
                return  # another LightningModule: its own load_state_dict decides
            if self.model_given:
                theirs, ours = _flatten(_plain(hparams)), _flatten(current)
                defaults = _module_defaults()
                differ = [
                    k for k in sorted(set(theirs) | set(ours))
                    if k not in NOT_ARCHITECTURE and theirs.get(k, defaults.get(k, "<unset>")) != ours.get(k, "<unset>")
                ]
                if differ:
                    shown = "; ".join(
                        f"{k} is {theirs.get(k, '<unset>')!r} there, {ours.get(k, '<unset>')!r} here" for k in differ[:3]
                    )
                    more = f" (and {len(differ) - 3} more)" if len(differ) > 3 else ""
                    raise ConfigError(
                        f"checkpoint {ckpt_path} is of another architecture than the config asks for: {shown}{more}; "
                        "use the config it was trained with, or give no model settings to rebuild it from the checkpoint"
                    )
                return
            unknown = sorted(set(hparams) - set(current))
            if unknown:
                raise ConfigError(
                    f"checkpoint {ckpt_path} was not written by LOVMMModule (hyper-parameters {', '.join(unknown)})"
                )
            self.config = self.parser.parse_object({sub: {"model": hparams}}, self.config)

    return LovmmCLI


def _make_wandb_logger_class():
    from lightning.pytorch.loggers import WandbLogger as _Wandb

    class WandbLogger(_Wandb):
        """Weights & Biases logger that stays offline unless ``WANDB_MODE`` (or ``offline``) says otherwise."""

        def __init__(self, offline: bool | None = None, **kwargs: Any) -> None:
            if offline is None:
                offline = os.environ.get("WANDB_MODE", "offline").lower() not in ("online", "run")
            super().__init__(offline=offline, **kwargs)

    WandbLogger.__module__ = __name__
    return WandbLogger


def __getattr__(name: str) -> Any:
    # ``lovmm.models.cli.WandbLogger`` is built on first use (wandb and its Lightning logger are optional)
    if name == "WandbLogger":
        cls = _make_wandb_logger_class()
        globals()[name] = cls
        return cls
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def run_cli(argv: list[str], run: bool = True) -> Any:
    """Run one LightningCLI verb in-process and return the LightningCLI object (raises on errors).

    ``run=False`` parses and instantiates only (the verb is then ignored).
    """
    if not argv or argv[0] not in VERBS:
        raise ConfigError(f"the first argument must be one of {', '.join(VERBS)}, got {argv[:1]}")
    from jsonargparse import lazy_instance
    from lightning.pytorch.loggers import CSVLogger

    import lovmm.data.datasets
    import lovmm.data.synthetic  # noqa: F401

    cli_class = _build_cli_class()
    with tempfile.TemporaryDirectory(prefix="lovmm-cli-") as workdir:
        args, names, model_given, root_dir = prepare_argv(list(argv), workdir)
        cli_class.model_given = model_given
        model_class, subclass_mode_model = _model_class(args)
        run_name = "+".join(names) if names else "lovmm"
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=".*LightningCLI's args parameter.*")
            warnings.filterwarnings("ignore", message=".*does not have many workers.*")
            return cli_class(
                model_class,
                subclass_mode_model=subclass_mode_model,
                subclass_mode_data=True,
                args=args if run else args[1:],
                run=run,
                seed_everything_default=0,
                trainer_defaults={
                    # logs and checkpoints go under trainer.default_root_dir (runs/ unless given):
                    # ROOT/<config names>/version_N/{metrics.csv,config.yaml,checkpoints/}
                    "default_root_dir": DEFAULT_ROOT_DIR,
                    "logger": lazy_instance(CSVLogger, save_dir=root_dir, name=run_name),
                    "accelerator": "auto",
                },
                save_config_kwargs={"overwrite": True},
                parser_kwargs={"exit_on_error": False},
                auto_configure_optimizers=False,
            )


def _model_class(args: list[str]) -> tuple[type, bool]:
    """LOVMMModule, or any LightningModule (subclass mode) when the merged config's ``model`` has a ``class_path``."""
    from lovmm.models.modules import LOVMMModule

    for i, arg in enumerate(args[:-1]):
        if arg == "--config":
            model = (load_yaml_config(args[i + 1]) or {}).get("model")
            if isinstance(model, Mapping) and "class_path" in model:
                import lightning

                return lightning.LightningModule, True
            break
    return LOVMMModule, False


def instantiate(configs: list[str], args: list[str] = ()) -> Any:
    """Build the model, DataModule and Trainer of some config files (merged as `lovmm fit` does) without running.

    For notebooks and tests: ``cli = instantiate(["configs/tiny.yaml", "configs/ablations/3dof.yaml"])``
    then ``cli.model``, ``cli.datamodule``, ``cli.trainer``.
    """
    argv = ["fit"] + [a for c in configs for a in ("--config", str(c))] + list(args)
    return run_cli(argv, run=False)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the LightningCLI verbs: ``argv[0]`` is the verb; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    verb = argv[0] if argv else "fit"
    from jsonargparse import ArgumentError

    try:
        # bad input is a LovmmError (ConfigError, RegistryError, CheckpointMismatchError, ...), a
        # jsonargparse ArgumentError, or a ValueError/TypeError raised while configuring
        return exit_on_user_error(run_cli, argv, f"lovmm {verb}", also=(ArgumentError,),
                                  also_if=_bad_argument_while_configuring)
    except SystemExit as exc:  # --help, --print_config
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2


def _bad_argument_while_configuring(exc: BaseException) -> bool:
    """A ValueError/TypeError of a constructor's argument checks (plugins, DataModules): one clear line."""
    return isinstance(exc, (ValueError, TypeError)) and _raised_while_configuring(exc)


def _raised_while_configuring(exc: BaseException) -> bool:
    """Whether an exception came from building the model/data (a config problem), not from running."""
    tb = exc.__traceback__
    while tb is not None:
        # building the classes, DataModule.setup, and the model's check that a batch fits its
        # config (image_shape vs the data's image size) are configuration problems, not bugs
        if tb.tb_frame.f_code.co_name in ("instantiate_classes", "_instantiate_trainer", "setup", "_check_batch"):
            return True
        tb = tb.tb_next
    return False
