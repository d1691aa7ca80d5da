"""The plugin registry: registration, lookup, building, errors and entry-point discovery."""

from __future__ import annotations

import sys
import types
from importlib import metadata

import pytest

from lovmm import registry as reg
from lovmm.registry import REGISTRIES, Registry, RegistryError


def make_registry() -> Registry:
    r: Registry = Registry("widget")

    @r.register("square")
    class Square:
        """A square widget."""

        def __init__(self, size: int = 2, colour: str = "red") -> None:
            self.size, self.colour = size, colour

    @r.register("round", aliases=("circle",))
    def make_round(radius: float = 1.0) -> dict:
        """A round widget."""
        return {"radius": radius}

    return r


def test_build_from_name_mapping_and_kwargs():
    r = make_registry()
    assert r.build("square").size == 2
    w = r.build({"name": "square", "size": 5}, colour="blue")
    assert (w.size, w.colour) == (5, "blue")
    assert r.build("circle", radius=3.0) == {"radius": 3.0}
    assert r.names() == ["round", "square"]
    assert r.names("sq*") == ["square"]
    assert "circle" in r and "hexagon" not in r


def test_duplicate_name_is_an_error():
    r = make_registry()
    with pytest.raises(RegistryError, match="already registered"):

        @r.register("square")
        class Other:  # noqa: F841
            pass


def test_unknown_name_lists_known_ones():
    r = make_registry()
    with pytest.raises(RegistryError) as info:
        r.build("hexagon")
    msg = str(info.value)
    assert "unknown widget 'hexagon'" in msg and "round, square" in msg
    assert "\n" not in msg


def test_unknown_argument_lists_accepted_ones():
    r = make_registry()
    with pytest.raises(RegistryError, match=r"unknown argument\(s\) 'sise'; it takes: size, colour"):
        r.build({"name": "square", "sise": 3})


def test_mapping_without_name_and_wrong_type():
    r = make_registry()
    with pytest.raises(RegistryError, match="has no 'name'"):
        r.build({"size": 3})
    with pytest.raises(RegistryError, match="not int"):
        r.build(3)  # type: ignore[arg-type]


def test_lazy_locations_are_imported_on_first_lookup(tmp_path, monkeypatch):
    r: Registry = Registry("gadget", ("lovmm_test_lazy_plugins",))
    monkeypatch.setattr(reg, "_ENTRY_POINTS_LOADED", True)
    (tmp_path / "lovmm_test_lazy_plugins.py").write_text(
        "import builtins\n"
        "builtins._lovmm_test_registry.add('lazy', lambda: 'built')\n"
    )
    import builtins

    monkeypatch.setattr(builtins, "_lovmm_test_registry", r, raising=False)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "lovmm_test_lazy_plugins", raising=False)
    assert "lovmm_test_lazy_plugins" not in sys.modules
    assert r.build("lazy") == "built"  # the first lookup imported the module
    assert "lovmm_test_lazy_plugins" in sys.modules


def test_entry_point_plugins_are_loaded(monkeypatch):
    calls = []
    ep = metadata.EntryPoint(name="fake", value="lovmm_fake_ep:setup", group=reg.ENTRY_POINT_GROUP)
    fake = types.ModuleType("lovmm_fake_ep")
    fake.setup = lambda: calls.append("setup")  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "lovmm_fake_ep", fake)
    monkeypatch.setattr(reg, "_ENTRY_POINTS_LOADED", False)
    monkeypatch.setattr(reg.metadata, "entry_points", lambda group: [ep] if group == reg.ENTRY_POINT_GROUP else [])
    assert reg.load_entry_point_plugins() == ["fake"]
    assert calls == ["setup"]
    assert reg.load_entry_point_plugins() == []  # only once


def test_every_kind_has_a_registry():
    expected = {"encoder", "text_encoder", "fusion", "crop", "head", "augmentation", "task", "scene",
                "parser", "map_embedder", "planner"}
    assert set(REGISTRIES) == expected
