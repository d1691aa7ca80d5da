"""The README opens with the two commands, and .ci/run runs exactly the second one."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return [b.strip() for b in re.findall(r"```(?:bash|sh)\n(.*?)```", text, flags=re.S)]


def test_readme_starts_with_main_job_then_tests():
    cmds = readme_commands()
    assert len(cmds) >= 2
    assert "lovmm quickstart" in cmds[0] and "pip install" in cmds[0]
    assert "pytest" in cmds[1] and "pip install" in cmds[1]


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()[-1].strip()
    readme_test = readme_commands()[1].replace("pip install -e", "pip install -q -e")
    assert ci == readme_test
