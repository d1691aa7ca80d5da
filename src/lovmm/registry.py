"""One registry type, one instance per plugin kind.

Plugins register a class (or a factory function) with a decorator::

    from lovmm.registry import ENCODERS

    @ENCODERS.register("transporter-resnet")
    class TransporterResNet(nn.Module):
        def __init__(self, in_channels: int = 6, out_channels: int = 3, bottleneck: bool = True): ...

and are built from a name or a config mapping::

    ENCODERS.build("transporter-resnet", out_channels=3)
    ENCODERS.build({"name": "transporter-resnet", "bottleneck": False})

Duplicate names are an error; an unknown name, or an argument the constructor does not take,
fails with one line naming what was wrong and what would be right.

Modules that hold registrations are imported lazily on the first lookup (the ``locations`` of
each registry), and third-party packages add theirs through the ``lovmm.plugins`` entry-point
group: each entry point names a module (or a callable) that registers on import.
"""

from __future__ import annotations

import fnmatch
import importlib
import inspect
import logging
from collections.abc import Callable, Iterator, Mapping
from importlib import metadata
from typing import Any, Generic, TypeVar

from lovmm.errors import LovmmError

log = logging.getLogger(__name__)

T = TypeVar("T")

ENTRY_POINT_GROUP = "lovmm.plugins"


class RegistryError(LovmmError, KeyError):
    """An unknown plugin name, a duplicate registration or a bad plugin argument."""

    def __str__(self) -> str:  # KeyError quotes its message; we want the plain line
        return str(self.args[0]) if self.args else ""


class Registry(Generic[T]):
    """A named collection of builders of one kind (encoder, task, parser, ...)."""

    def __init__(self, kind: str, locations: tuple[str, ...] = ()) -> None:
        self.kind = kind
        self.locations = tuple(locations)
        self._items: dict[str, Callable[..., T]] = {}
        self._aliases: dict[str, str] = {}
        self._loaded = False

    # -- registration -----------------------------------------------------------------
    def register(
        self, name: str | None = None, *, aliases: tuple[str, ...] = ()
    ) -> Callable[[Callable[..., T]], Callable[..., T]]:
        """Decorator: register ``obj`` under ``name`` (default: the object's ``__name__``)."""

        def deco(obj: Callable[..., T]) -> Callable[..., T]:
            key = name or obj.__name__
            self.add(key, obj)
            for alias in aliases:
                self.add_alias(alias, key)
            return obj

        return deco

    def add(self, name: str, obj: Callable[..., T]) -> None:
        """Register ``obj`` under ``name``; a name already taken is an error."""
        if name in self._items or name in self._aliases:
            existing = self._items.get(name) or self._items[self._aliases[name]]
            if existing is obj:  # the same object imported twice (e.g. module reload)
                return
            raise RegistryError(
                f"{self.kind} '{name}' is already registered by {_qualname(existing)}; "
                f"pick another name for {_qualname(obj)}"
            )
        self._items[name] = obj
        try:
            obj.registry_name = name  # type: ignore[attr-defined]
        except (AttributeError, TypeError):
            pass

    def add_alias(self, alias: str, target: str) -> None:
        """Make ``alias`` resolve to ``target`` (kept for renamed plugins)."""
        if alias in self._items or alias in self._aliases:
            raise RegistryError(f"{self.kind} alias '{alias}' is already taken")
        self._aliases[alias] = target

    # -- lookup -----------------------------------------------------------------------
    def _ensure_loaded(self) -> None:
        if self._loaded:
            return
        self._loaded = True
        for mod in self.locations:
            try:
                importlib.import_module(mod)
            except ModuleNotFoundError as exc:
                if exc.name != mod:  # a broken import inside the module is a real error
                    raise
                log.debug("%s registry: location %s is not installed yet; skipped", self.kind, mod)
        load_entry_point_plugins()

    def get(self, name: str) -> Callable[..., T]:
        """The builder registered under ``name``."""
        self._ensure_loaded()
        key = self._aliases.get(name, name)
        if key not in self._items:
            known = ", ".join(self.names()) or "(none registered)"
            raise RegistryError(f"unknown {self.kind} '{name}'; known {self.kind}s: {known}")
        return self._items[key]

    def __contains__(self, name: object) -> bool:
        self._ensure_loaded()
        return name in self._items or name in self._aliases

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def names(self, pattern: str = "*") -> list[str]:
        """Sorted registered names, optionally filtered by a glob pattern (``*resnet*``)."""
        self._ensure_loaded()
        return sorted(n for n in self._items if fnmatch.fnmatch(n, pattern))

    def items(self) -> list[tuple[str, Callable[..., T]]]:
        return [(n, self._items[n]) for n in self.names()]

    # -- building ---------------------------------------------------------------------
    def build(self, spec: str | Mapping[str, Any] | None = None, /, **kwargs: Any) -> T:
        """Build a plugin from a name or a mapping ``{"name": ..., **kwargs}``.

        Keyword arguments override those in the mapping. Arguments the builder does not
        accept fail with the list of those it does.
        """
        if spec is None:
            raise RegistryError(f"no {self.kind} given; known {self.kind}s: {', '.join(self.names())}")
        if isinstance(spec, str):
            name, args = spec, {}
        elif isinstance(spec, Mapping):
            args = dict(spec)
            name = args.pop("name", None)
            if name is None:
                raise RegistryError(
                    f"{self.kind} config {dict(spec)!r} has no 'name'; "
                    f"known {self.kind}s: {', '.join(self.names())}"
                )
        else:
            raise RegistryError(
                f"a {self.kind} is given by a name or a mapping with 'name', not {type(spec).__name__}"
            )
        args.update(kwargs)
        builder = self.get(name)
        check_arguments(builder, args, f"{self.kind} '{name}'")
        return builder(**args)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {len(self._items)} registered)"


def check_arguments(builder: Callable[..., Any], args: Mapping[str, Any], what: str) -> None:
    """Raise one clear line when ``args`` holds names ``builder`` does not take."""
    try:
        sig = inspect.signature(builder)
    except (TypeError, ValueError):
        return
    params = sig.parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return
    accepted = [n for n, p in params.items() if p.kind is not inspect.Parameter.VAR_POSITIONAL and n != "self"]
    unknown = [k for k in args if k not in accepted]
    if unknown:
        raise RegistryError(
            f"{what} got unknown argument(s) {', '.join(map(repr, unknown))}; "
            f"it takes: {', '.join(accepted) or '(no arguments)'}"
        )


def _qualname(obj: object) -> str:
    return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', repr(obj))}"


_ENTRY_POINTS_LOADED = False


def load_entry_point_plugins() -> list[str]:
    """Import every module named in the ``lovmm.plugins`` entry-point group (once)."""
    global _ENTRY_POINTS_LOADED
    if _ENTRY_POINTS_LOADED:
        return []
    _ENTRY_POINTS_LOADED = True
    loaded = []
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        try:
            obj = ep.load()
        except Exception as exc:  # a broken third-party plugin must not hide the others
            log.warning("lovmm plugin entry point %r (%s) failed to load: %s", ep.name, ep.value, exc)
            continue
        if callable(obj) and not inspect.ismodule(obj):
            obj()
        loaded.append(ep.name)
    return loaded


# One registry per plugin kind. ``locations`` are the modules that hold the core registrations.
ENCODERS: Registry = Registry("encoder", ("lovmm.models.encoders",))
TEXT_ENCODERS: Registry = Registry("text encoder", ("lovmm.models.text_encoders",))
FUSIONS: Registry = Registry("fusion", ("lovmm.models.fusion",))
CROPS: Registry = Registry("crop", ("lovmm.models.crops",))
HEADS: Registry = Registry("head", ("lovmm.models.heads",))
AUGMENTATIONS: Registry = Registry("augmentation", ("lovmm.data.augment",))
TASKS: Registry = Registry("task", ("lovmm.sim.tasks", "lovmm.sim.ovmm_tasks"))
SCENES: Registry = Registry("scene", ("lovmm.sim.scenes",))
PARSERS: Registry = Registry("parser", ("lovmm.lang",))
MAP_EMBEDDERS: Registry = Registry("map embedder", ("lovmm.mapping.embedders", "lovmm.perception.embedder"))
PLANNERS: Registry = Registry("planner", ("lovmm.nav.planners",))

REGISTRIES: dict[str, Registry] = {
    "encoder": ENCODERS,
    "text_encoder": TEXT_ENCODERS,
    "fusion": FUSIONS,
    "crop": CROPS,
    "head": HEADS,
    "augmentation": AUGMENTATIONS,
    "task": TASKS,
    "scene": SCENES,
    "parser": PARSERS,
    "map_embedder": MAP_EMBEDDERS,
    "planner": PLANNERS,
}
