"""The package's imports run one way: the import-linter contract of ``pyproject.toml`` holds, and
the graph of ``lovmm.*`` packages is acyclic, imports inside functions counted.

Both read every module's whole AST, so ``import`` statements inside functions count as much as
those at the top of a module. The only edges left out are the contract's ``ignored_imports``
(CLI verbs inside a lower package that reach up), the same for both checks.
"""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import textwrap
from collections import defaultdict
from pathlib import Path

import pytest
import tomllib

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "lovmm"


def ignored_imports() -> set[tuple[str, str]]:
    """The contract's ``ignored_imports`` as (importer, imported) pairs."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    out = set()
    for contract in cfg["contracts"]:
        for line in contract.get("ignored_imports", ()):
            a, b = (s.strip() for s in line.split("->"))
            out.add((a, b))
    return out


def module_name(path: Path, src: Path = SRC) -> str:
    parts = list(path.relative_to(src.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports_of(path: Path, name: str) -> set[str]:
    """Every ``lovmm`` module or name ``path`` imports, wherever the statement is (functions included)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return {m for m in out if m == "lovmm" or m.startswith("lovmm.")}


def node_of(module: str) -> str:
    """The graph node of a module: its top-level package or module (``lovmm.X``)."""
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 1 else module


def package_graph(src: Path = SRC, ignore: set[tuple[str, str]] = frozenset()) -> tuple[
        dict[str, set[str]], dict[tuple[str, str], list[str]]]:
    """``{node: nodes it imports}`` among ``lovmm.*`` (and why: ``importer -> imported`` lines),
    leaving out the ``ignore`` (importer, imported) pairs."""
    files = {module_name(p, src): p for p in src.rglob("*.py")}
    graph: dict[str, set[str]] = defaultdict(set)
    why: dict[tuple[str, str], list[str]] = defaultdict(list)
    for name, path in files.items():
        for target in imports_of(path, name):
            if target not in files or (name, target) in ignore:  # a name imported from a module
                continue
            a, b = node_of(name), node_of(target)
            if a != b and b != "lovmm":
                graph[a].add(b)
                why[(a, b)].append(f"{name} -> {target}")
    return graph, why


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(set(graph) | {w for ws in graph.values() for w in ws}):
        if v not in index:
            visit(v)
    return out


def test_package_graph_is_acyclic() -> None:
    graph, why = package_graph(ignore=ignored_imports())
    found = cycles(graph)
    detail = [f"{a} -> {b}: {', '.join(why[(a, b)][:3])}" for comp in found for a in comp for b in graph[a] if b in comp]
    assert not found, f"package-level import cycles {found}:\n" + "\n".join(detail)


def test_the_checker_counts_imports_inside_functions(tmp_path) -> None:
    pkg = tmp_path / "lovmm"
    for sub in ("a", "b"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "x.py").write_text("from lovmm.b import y\n")
    (pkg / "b" / "y.py").write_text(textwrap.dedent("""
        def late():
            from lovmm.a.x import y  # only inside a function
            return y
    """))
    graph, _ = package_graph(pkg)
    assert cycles(graph) == [["lovmm.a", "lovmm.b"]]


def _lint_imports(pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    exe = shutil.which("lint-imports")
    cmd = [exe] if exe else [sys.executable, "-c", "from importlinter.cli import lint_imports_command; lint_imports_command()"]
    env = dict(os.environ)
    if pythonpath is not None:  # analyse a copy of the package first on the path
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return subprocess.run(cmd + ["--no-cache"], cwd=ROOT, capture_output=True, text=True, check=False, env=env)


def test_import_linter_contract_holds() -> None:
    pytest.importorskip("importlinter")
    res = _lint_imports()
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "0 broken" in res.stdout


def test_import_linter_counts_imports_inside_functions(tmp_path) -> None:
    """A deliberate bad import, inside a function, of a layer above (core importing the agent) breaks the
    contract: checked on a copy of the package (the sources only), so the tree itself is never touched."""
    pytest.importorskip("importlinter")
    copy = tmp_path / "src"
    shutil.copytree(SRC, copy / "lovmm", ignore=lambda d, names: [
        n for n in names if not (n.endswith(".py") or (Path(d) / n).is_dir()) or n == "__pycache__"])
    (copy / "lovmm" / "core" / "_layers_probe.py").write_text(
        "def probe():\n    from lovmm.agent import OvmmAgent\n\n    return OvmmAgent\n")
    res = _lint_imports(copy)
    assert res.returncode != 0 and "lovmm.core._layers_probe -> lovmm.agent" in res.stdout, res.stdout[-4000:]
