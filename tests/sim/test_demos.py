"""`lovmm demos`: index, resume, corrupt files, kill-and-resume, errors, previews."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lovmm.data.episode import load_episode
from lovmm.demos import make as demos

TASK = "carpet-bed-put-block-in-bowl"


def _index(folder: Path) -> dict:
    return json.loads((folder / "index.json").read_text())


def test_demos_writes_index_and_resumes(tmp_path, capsys):
    assert demos.main(["--task", TASK, "--split", "val", "--n", "3", "--out", str(tmp_path), "--quiet", "--preview"]) == 0
    folder = tmp_path / TASK / "val"
    idx = _index(folder)
    assert idx["task"] == TASK and idx["split"] == "val" and len(idx["episodes"]) == 3
    for e in idx["episodes"]:
        assert set(e) >= {"seed", "file", "lang", "tsr", "n_steps"} and e["tsr"] == 1.0
        assert e["seed"] % 3 == 1  # val seeds
        data = load_episode(folder / e["file"])
        assert len(data["lang"]) == e["n_steps"] and str(data["lang"][0]) == e["lang"]
    assert sorted(p.name for p in (folder / "preview").glob("*.png"))
    mtimes = {p.name: p.stat().st_mtime_ns for p in folder.glob("*.npz")}
    # a second run with a larger n keeps what is there and adds the rest
    assert demos.main(["--task", TASK, "--split", "val", "--n", "4", "--out", str(tmp_path), "--quiet"]) == 0
    assert len(_index(folder)["episodes"]) == 4
    assert all(folder.joinpath(n).stat().st_mtime_ns == m for n, m in mtimes.items())
    # a corrupt file is reported by name and regenerated with the same bytes as before
    victim = folder / idx["episodes"][1]["file"]
    good = victim.read_bytes()
    victim.write_bytes(good[: len(good) // 2])
    capsys.readouterr()
    assert demos.main(["--task", TASK, "--split", "val", "--n", "4", "--out", str(tmp_path), "--quiet"]) == 0
    assert str(victim) in capsys.readouterr().err
    assert victim.read_bytes() == good


def test_unknown_task_is_one_error_line(tmp_path, capsys):
    assert demos.main(["--task", "nope", "--split", "train", "--n", "1", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm demos: error: unknown task 'nope'") and "sofa-pack-boxes" in err[0]


def test_kill_mid_run_then_resume_completes(tmp_path):
    n = 8
    cmd = [sys.executable, "-m", "lovmm.cli", "demos", "--task", TASK, "--split", "train", "--n", str(n),
           "--out", str(tmp_path), "--quiet"]
    folder = tmp_path / TASK / "train"
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline and len(list(folder.glob("*.npz"))) < 2 and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, "the run finished before it could be killed; raise n"
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    done_before = len(list(folder.glob("*.npz")))
    assert 2 <= done_before < n
    rc = subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=600)
    assert rc.returncode == 0, rc.stderr.decode()
    leftovers = [p.name for p in folder.iterdir() if p.name.startswith(".")]
    assert not leftovers, f"partial files left: {leftovers}"
    idx = _index(folder)
    assert len(idx["episodes"]) == n
    for e in idx["episodes"]:
        load_episode(folder / e["file"])


@pytest.mark.slow
def test_two_workers_give_the_same_files(tmp_path):
    one, two = tmp_path / "one", tmp_path / "two"
    assert demos.main(["--task", TASK, "--split", "test", "--n", "4", "--out", str(one), "--quiet"]) == 0
    assert demos.main(["--task", TASK, "--split", "test", "--n", "4", "--out", str(two), "--quiet", "--workers", "2"]) == 0
    a, b = one / TASK / "test", two / TASK / "test"
    assert _index(a)["episodes"] == _index(b)["episodes"]
    for e in _index(a)["episodes"]:
        assert (a / e["file"]).read_bytes() == (b / e["file"]).read_bytes()
