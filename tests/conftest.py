"""Fixtures shared by the top-level tests."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from types import ModuleType
from typing import Callable

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture
def load_benchmark() -> Callable[[str], ModuleType]:
    """``load_benchmark("model_speed")``: a script of benchmarks/ imported as a module (it is no package)."""

    def load(name: str) -> ModuleType:
        spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    return load


# --- no test writes into the checkout ---------------------------------------------------------

CHECKOUT = Path(__file__).resolve().parents[1]
_CACHE_PARTS = ("__pycache__/", ".pytest_cache/", ".ruff_cache/", ".egg-info/", ".ipynb_checkpoints/")
# new files of these kinds under these folders are sources someone is writing, not test output
_SOURCE_DIRS = ("src/", "tests/", "configs/", "benchmarks/", "notebooks/", "plugins/")
_SOURCE_SUFFIXES = (".py", ".md", ".yaml", ".yml", ".toml", ".ipynb", ".txt", ".cfg")


def _checkout_litter() -> set[str] | None:
    """Untracked or ignored paths of the checkout (git's view), caches and new sources left out; None without git."""
    import shutil
    import subprocess

    if shutil.which("git") is None or not (CHECKOUT / ".git").exists():
        return None
    proc = subprocess.run(
        ["git", "status", "--porcelain", "-z", "--ignored", "--untracked-files=normal"],
        cwd=CHECKOUT, capture_output=True, text=True, check=False,
    )
    if proc.returncode != 0:
        return None
    out = set()
    for entry in proc.stdout.split("\0"):
        status, path = entry[:2], entry[3:]
        if status not in ("??", "!!") or any(part in f"/{path}" for part in _CACHE_PARTS):
            continue
        if not path.endswith("/") and path.startswith(_SOURCE_DIRS) and path.endswith(_SOURCE_SUFFIXES):
            continue
        out.add(path)
    return out


@pytest.fixture(scope="session", autouse=True)
def _no_test_writes_into_the_checkout():
    """Fails the run when tests left files in the checkout (use tmp_path, or monkeypatch.chdir(tmp_path))."""
    before = _checkout_litter()
    yield
    after = _checkout_litter()
    if before is None or after is None:
        return
    new = sorted(after - before)
    if new:
        pytest.fail(f"tests wrote into the checkout {CHECKOUT}: {', '.join(new)}; write under tmp_path instead", pytrace=False)
