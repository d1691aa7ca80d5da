"""lovmm.errors: one base for the user-facing errors and one way a command reports them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from lovmm.errors import LovmmError, exit_on_user_error, one_line

SRC = Path(__file__).resolve().parents[1] / "src" / "lovmm"

# exceptions that steer control flow inside lovmm or flag a bug in agent code, not bad user input
INTERNAL = {
    "TaskResetError",  # a seed whose layout cannot be built: the episode is skipped or ends
    "NoPathError",  # a planner's answer; the env and the controller turn it into ok=False
    "PolicyStop",  # the policy has no move: the episode ends
    "GroundTruthAccess",  # agent code reached for the evaluator's ground truth (a bug, keep the traceback)
    "_Retryable",  # the openai parser asks the server again
    "_DowngradeFormat",  # the openai parser retries with a looser response format
}


def _exception_classes() -> dict[str, list[str]]:
    """Every class in src/lovmm that looks like an exception: name -> the names of its bases."""
    classes: dict[str, list[str]] = {}
    for path in SRC.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ClassDef):
                bases = [b.id if isinstance(b, ast.Name) else getattr(b, "attr", "") for b in node.bases]
                assert node.name not in classes or not node.name.endswith("Error"), f"two classes named {node.name}"
                classes[node.name] = bases
    return classes


def test_every_user_facing_error_derives_from_lovmm_error_and_keeps_its_builtin_base():
    classes = _exception_classes()

    def under_lovmm(name: str, seen: frozenset[str] = frozenset()) -> bool:
        if name == "LovmmError":
            return True
        return any(b not in seen and under_lovmm(b, seen | {name}) for b in classes.get(name, []))

    errors = {n for n, bases in classes.items() if n.endswith(("Error", "Exception")) or n in INTERNAL}
    errors.discard("LovmmError")
    outside = sorted(n for n in errors - INTERNAL if not under_lovmm(n))
    assert not outside, f"user-facing errors not under LovmmError: {outside}"
    assert not [n for n in INTERNAL if under_lovmm(n)]
    assert len(errors - INTERNAL) >= 30

    from lovmm.eval.experiment.config import ExperimentConfigError
    from lovmm.registry import RegistryError

    assert issubclass(ExperimentConfigError, ValueError) and issubclass(RegistryError, KeyError)
    assert str(RegistryError("unknown encoder 'x'")) == "unknown encoder 'x'"


def test_the_two_scene_errors_have_distinct_names():
    from lovmm.mapping.scene import MapSceneError
    from lovmm.sim.scenes.base import SceneError

    assert MapSceneError is not SceneError
    assert issubclass(MapSceneError, LovmmError) and issubclass(SceneError, LovmmError)
    assert issubclass(MapSceneError, ValueError) and issubclass(SceneError, ValueError)


def test_errors_and_protocol_import_nothing_from_lovmm():
    for name in ("errors.py", "protocol.py"):
        tree = ast.parse((SRC / name).read_text())
        imported = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        imported += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [m for m in imported if m == "lovmm" or m.startswith("lovmm.")], name


class _Bad(LovmmError, ValueError):
    pass


def _raise(exc: BaseException):
    def fn(argv):
        raise exc

    return fn


def test_a_user_error_is_one_line_and_exit_2(capsys, monkeypatch):
    monkeypatch.delenv("LOVMM_DEBUG", raising=False)
    rc = exit_on_user_error(_raise(_Bad("no such task 'x';\n  choose one of a, b")), [], "lovmm eval")
    assert rc == 2
    assert capsys.readouterr().err.splitlines() == ["lovmm eval: error: no such task 'x'; choose one of a, b"]


def test_debug_shows_the_traceback(monkeypatch):
    monkeypatch.setenv("LOVMM_DEBUG", "1")
    with pytest.raises(_Bad, match="bad"):
        exit_on_user_error(_raise(_Bad("bad")), [], "lovmm eval")


def test_other_exceptions_propagate_and_builtins_count_only_when_named(capsys, monkeypatch):
    monkeypatch.delenv("LOVMM_DEBUG", raising=False)
    with pytest.raises(RuntimeError):
        exit_on_user_error(_raise(RuntimeError("a bug")), [], "lovmm run")
    with pytest.raises(FileNotFoundError):
        exit_on_user_error(_raise(FileNotFoundError("x.yaml")), [], "lovmm run")
    assert exit_on_user_error(_raise(FileNotFoundError("x.yaml")), [], "lovmm run", also=(FileNotFoundError,)) == 2
    assert capsys.readouterr().err == "lovmm run: error: x.yaml\n"
    only_type_errors = lambda exc: isinstance(exc, TypeError)
    assert exit_on_user_error(_raise(TypeError("n must be an int")), [], "lovmm fit", also_if=only_type_errors) == 2
    with pytest.raises(ValueError):
        exit_on_user_error(_raise(ValueError("v")), [], "lovmm fit", also_if=only_type_errors)


def test_the_exit_status_is_the_functions_int_or_0():
    assert exit_on_user_error(lambda argv: 3, ["a"], "p") == 3
    assert exit_on_user_error(lambda argv: None, ["a"], "p") == 0
    assert exit_on_user_error(lambda argv: {"run": 1}, ["a"], "p") == 0
    seen = []
    exit_on_user_error(seen.append, ["x", "y"], "p")
    assert seen == [["x", "y"]]


def test_one_line():
    assert one_line(KeyError("no plugin named x")) == "no plugin named x"  # KeyError's quotes dropped
    assert one_line(ValueError("a\n  b")) == "a b"
    assert one_line(ValueError()) == "ValueError"
