"""The one config merge: YAML files (or mappings) merged left to right with OmegaConf.

``lovmm fit`` (``lovmm.models.cli``), ``lovmm.models.loading.model_from_configs`` (eval, sweeps,
the notebook) and the benchmarks all read configs through :func:`merge_configs`, so
``--config A --config B`` means the same thing everywhere:

* an override states only what it changes, also inside the dict-valued model arguments (the
  plugin specs): ``model: {stream: {spatial: {bottleneck: false}}}`` keeps the other spatial
  settings;
* a mapping whose ``class_path`` (a class) or ``name`` (a registered plugin) differs from the
  one it overrides is a different thing and replaces it: the old arguments would not fit it
  (``configs/tiny.yaml`` + ``configs/plugins/timm_spatial.yaml``);
* anything that is not a mapping on both sides (lists, numbers, ``null``) is replaced;
* ``${...}`` interpolations are resolved after the merge, over the merged config (a data
  config's ``image_shape: ${oc.select:model.image_shape,null}`` follows the model it is merged with).

Errors (a missing file, malformed YAML, a file that is not a mapping, an interpolation naming
a key that does not exist) raise :class:`ConfigError` with one line naming the file or key.
"""

from __future__ import annotations

import copy
import os
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from lovmm.errors import LovmmError

# keys whose change makes a mapping a different object (its other keys are arguments of the old one)
IDENTITY_KEYS = ("class_path", "name")


class ConfigError(LovmmError, ValueError):
    """A config or command line that cannot be run as given."""


def load_yaml_config(path: str | os.PathLike) -> dict[str, Any]:
    """A YAML config file as a mapping (``${...}`` left unresolved); an empty file is ``{}``."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"config file {path} does not exist")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"config {path} is not valid YAML: {' '.join(str(exc).split())}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"config {path} cannot be read ({type(exc).__name__}: {exc})") from None
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"config {path} must hold a mapping (model:, data:, trainer:, ...), not {type(data).__name__}")
    return dict(data)


def _omegaconf_message(exc: BaseException) -> str:
    """An OmegaConf error as one line, without its trailing ``full_key: ... object_type=...``."""
    text = " ".join(str(exc).split())
    return re.sub(r"\s*full_key:.*$", "", text) or type(exc).__name__


def _replaced(base: Any, override: Any) -> bool:
    """Whether ``override`` replaces ``base`` instead of merging into it."""
    if not isinstance(base, Mapping) or not isinstance(override, Mapping):
        return True
    return any(tag in override and override.get(tag) != base.get(tag) for tag in IDENTITY_KEYS)


def _prune(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``base`` whose entries that ``override`` replaces are ``None`` (OmegaConf then merges the rest).

    ``None`` rather than deleting keeps each key where it was, so printed configs keep their order.
    """
    out = {}
    for key, value in base.items():
        if key not in override:
            out[key] = copy.deepcopy(value)
        else:
            out[key] = None if _replaced(value, override[key]) else _prune(value, override[key])
    return out


def _as_mapping(item: str | os.PathLike | Mapping[str, Any]) -> tuple[dict[str, Any], str]:
    if isinstance(item, Mapping):
        return dict(item), "a config mapping"
    if isinstance(item, (str, os.PathLike)):
        return load_yaml_config(item), f"config {item}"
    raise ConfigError(f"a config is a YAML file path or a mapping, not {type(item).__name__}")


def merge_configs(items: list[str | os.PathLike | Mapping[str, Any]], resolve: bool = True) -> dict[str, Any]:
    """The configs (file paths or mappings) merged left to right as plain dicts, interpolations resolved.

    ``resolve=False`` leaves ``${...}`` strings as they are (for merging in more configs later).
    """
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    merged: dict[str, Any] = {}
    for item in items:
        data, what = _as_mapping(item)
        try:
            node = OmegaConf.merge(OmegaConf.create(_prune(merged, data)), OmegaConf.create(data))
        except (OmegaConfBaseException, TypeError, ValueError) as exc:
            where = getattr(exc, "full_key", None)
            at = f" at {where}" if where else ""
            raise ConfigError(f"{what} cannot be merged{at}: {_omegaconf_message(exc)}") from None
        merged = OmegaConf.to_container(node, resolve=False)
    if not resolve:
        return merged
    try:
        return OmegaConf.to_container(OmegaConf.create(merged), resolve=True)
    except OmegaConfBaseException as exc:
        where = getattr(exc, "full_key", None) or "?"
        raise ConfigError(f"config value {where} cannot be resolved: {_omegaconf_message(exc)}") from None


__all__ = ["IDENTITY_KEYS", "ConfigError", "load_yaml_config", "merge_configs"]
