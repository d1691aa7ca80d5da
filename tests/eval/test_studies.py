"""The study configs (configs/experiments/*.yaml with ``study:``): each names a module of
lovmm.eval.studies with a ``main``, and ``lovmm experiment CONFIG --tiny`` runs one end to end."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pytest
import yaml

from lovmm.eval.experiment import cli
from lovmm.eval.experiment import config as xcfg
from lovmm.eval.studies import load_data

REPO = Path(__file__).resolve().parents[2]
STUDY_CONFIGS = sorted(p for p in (REPO / "configs" / "experiments").glob("*.yaml")
                       if "study" in (yaml.safe_load(p.read_text()) or {}))


def test_every_study_has_a_config():
    names = {p.stem for p in (REPO / "src" / "lovmm" / "eval" / "studies").glob("*.py") if p.stem != "__init__"}
    assert names and names <= {xcfg.load_study(p)["study"] for p in STUDY_CONFIGS}


@pytest.mark.parametrize("path", STUDY_CONFIGS, ids=lambda p: p.stem)
def test_a_study_config_loads_and_names_a_study_with_main(path, capsys):
    study = xcfg.load_study(path)
    assert study["args"] and all(isinstance(a, str) for a in study["args"])
    mod = importlib.import_module(f"lovmm.eval.studies.{study['study']}")
    assert callable(mod.main)
    if "tiny_args" in yaml.safe_load(path.read_text()):
        assert isinstance(xcfg.load_study(path, tiny=True)["args"], list)
    assert cli.main([str(path), "--dry-run"]) == 0  # prints the call, runs nothing
    assert f"lovmm.eval.studies.{study['study']}" in capsys.readouterr().out


def test_the_parser_study_runs_end_to_end_from_its_config(tmp_path):
    out = tmp_path / "paraphrases.json"
    assert cli.main([str(REPO / "configs" / "experiments" / "parser_paraphrases.yaml"), "--tiny",
                     "--out", str(out)]) == 0
    result = json.loads(out.read_text())
    sets = load_data("paraphrases.json")["sets"]
    assert {name: row["n"] for name, row in result["sets"].items()} == {n: len(s["cases"]) for n, s in sets.items()}
    assert result["command"] == "python -m lovmm.eval.studies.parser_paraphrases --parser rules"


def test_the_held_out_phrasings_are_data_the_localisation_study_reads():
    from lovmm.eval.studies import localisation

    sets = load_data("held_out_phrasings.json")["sets"]
    assert list(sets) == [p for p in localisation.PHRASINGS if p.startswith("held_out")]
    assert localisation.HELD_OUT_SETS == {k: s["phrases"] for k, s in sets.items()}
    assert all(len(s["phrases"]) == 15 and s["about"] for s in sets.values())
