"""notebooks/affordance_maps.ipynb runs headless (tiny settings) and saves its figures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "affordance_maps.ipynb"


def test_affordance_notebook_executes_and_saves_figures(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    figures = tmp_path / "figures"
    monkeypatch.setenv("LOVMM_NB_OUT", str(figures))
    monkeypatch.setenv("LOVMM_NB_DEMOS", "1")
    monkeypatch.setenv("LOVMM_NB_STEPS", "2")
    monkeypatch.setenv("LOVMM_NB_THREADS", "1")
    monkeypatch.setenv("LOVMM_NB_CONFIGS", str(ROOT / "configs" / "tiny.yaml"))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}})
    client.execute()
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []) if o.get("output_type") == "error"]
    assert not errors
    for name in ("affordance.png", "place_rotations.png", "place_pose_3d.png"):
        path = figures / name
        assert path.is_file() and path.stat().st_size > 5000, name
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the notebook displayed its figures inline, too
    images = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(images) >= 3
    assert os.environ.get("LOVMM_NB_OUT") == str(figures)
