"""Tables from hand-made result JSONs match the expected Markdown and CSV."""

from __future__ import annotations

import csv
import io

import pytest

from lovmm.eval.tables import ResultsError, build_tables, write_tables


def _tables(folders):
    return {t.name: t for t in build_tables(folders)}


def test_table_i_methods_by_n(tmp_path, make_result_run):
    a = make_result_run(tmp_path, "l1", "lovmm", 1, "map", {"bedroom-sofa-pack-boxes": [1.0, 0.0], "bedroom-sofa-pack-google-group": [0.5]})
    b = make_result_run(tmp_path, "l100", "lovmm", 100, "map", {"bedroom-sofa-pack-boxes": [1.0, 1.0]})
    t = _tables([a, b])["table1_seen_ovmm"]
    md = t.to_markdown()
    assert md.splitlines()[0] == "### Table I: seen OVMM tasks (TSR %)"
    header = md.splitlines()[2]
    assert header == (
        "| Method | Task-A n=1 | Task-A n=100 | Task-B n=1 | Task-B n=100 | Task-C n=1 | Task-C n=100 "
        "| Task-D n=1 | Task-D n=100 |"
    )
    assert "| LOVMM | 50.0 | 100.0 | 50.0 | – | – | – | – | – |" in md
    # second block: E-H and the averages (A: 50 and B: 50 at n=1 -> 50; n=100 -> 100)
    assert "| LOVMM | – | – | – | – | – | – | – | – | 50.0 | 100.0 |" in md
    rows = list(csv.reader(io.StringIO(t.to_csv())))
    assert rows[0][:3] == ["method", "Task-A n=1", "Task-A n=100"]
    assert rows[1][:3] == ["LOVMM", "50.0", "100.0"]
    assert rows[1][-2:] == ["50.0", "100.0"]


def test_table_vi_fnr_rows_and_bold_best(tmp_path, make_result_run):
    fnr = make_result_run(tmp_path, "fnr", "cliport", 100, "fnr", {"guestroom-bed-table-organize-bottles": [0.0, 0.2]})
    lov = make_result_run(tmp_path, "lov", "lovmm", 100, "map", {"guestroom-bed-table-organize-bottles": [0.5, 0.3]})
    tables = _tables([fnr, lov])
    md = tables["table6_fnr"].to_markdown()
    assert "| FNR+CLIPort | 10.0 | – | – | – |" in md
    assert "| LOVMM | **40.0** | – | – | – |" in md
    # Table II holds only map-navigation rows
    md2 = tables["table2_unseen_ovmm"].to_markdown()
    assert "FNR" not in md2 and "| LOVMM | 40.0 |" in md2


def test_without_an_fnr_run_there_is_no_table_vi(tmp_path, make_result_run):
    lov = make_result_run(tmp_path, "lov", "lovmm", 100, "map", {"guestroom-bed-table-organize-bottles": [0.5, 0.3]})
    tables = _tables([lov])
    assert "table2_unseen_ovmm" in tables and "table6_fnr" not in tables


def test_table_iv_tabletop_and_iii_ablations(tmp_path, make_result_run):
    runs = [
        make_result_run(tmp_path, "t6", "transporter6dof", 10, "map", {"basket-pack-shoes": [0.0]}),
        make_result_run(tmp_path, "lo", "lovmm", 100, "map", {"sofa-pack-boxes": [1.0, 0.5]}),
        make_result_run(tmp_path, "na", "no_aug", 100, "map", {"sofa-pack-boxes": [0.25, 0.25]}),
    ]
    tables = _tables(runs)
    t4 = tables["table4_tabletop"].to_markdown()
    assert "| Method | bed-table-organize-bottles n=10 | basket-pack-shoes n=10 | desk-corner-tidy-food n=10 |" in t4
    assert "| Transporter6DoF | – | 0.0 | – |" in t4
    t3 = tables["table3_ablations"]
    md = t3.to_markdown()
    assert "| W/o data augmentation | 25.0 | 25.0 |" in md
    assert "| Original | **75.0** | **75.0** |" in md
    assert md.index("W/o data augmentation") < md.index("Original")


def test_write_tables_files_and_errors(tmp_path, make_result_run):
    run = make_result_run(tmp_path, "o", "oracle", None, "map", {"sofa-pack-boxes": [1.0]})
    written = write_tables([run], tmp_path / "tables")
    names = {p.name for p in written}
    assert {"tables.md", "results_long.csv", "tabletop_seen.md", "tabletop_seen.csv"} <= names
    long = (tmp_path / "tables" / "results_long.csv").read_text().splitlines()
    assert long[1] == "oracle,,none,tabletop,sofa-pack-boxes,A,1,1.0000,1.0000"
    with pytest.raises(ResultsError, match="no episode results"):
        build_tables([tmp_path / "tables"])
    with pytest.raises(ResultsError, match="does not exist"):
        build_tables([tmp_path / "nope"])


@pytest.mark.parametrize(
    ("method", "nav", "label"),
    [
        ("lovmm", "map", "LOVMM"),
        ("cliport-seed3", "map", "CLIPort, seed 3"),
        ("lovmm-se3fine-seed4", "map", "LOVMM (se3fine), seed 4"),
        ("lovmm-seedless", "map", "LOVMM (seedless)"),
        ("lovmm-3dof@n100-seed0", "map", "LOVMM (3-DoF), seed 0"),
        ("lovmm-no-aug@n100-seed1", "fnr", "FNR+LOVMM (no aug), seed 1"),
        ("lovmm-se3fine@n1-seed2", "map", "LOVMM (se3fine), seed 2"),
        ("cliport@n1-seed0", "map", "CLIPort, seed 0"),
        ("transporter6dof@n100-odd", "map", "Transporter6DoF (n100-odd)"),
    ],
)
def test_method_labels_of_experiment_runs(method, nav, label):
    from lovmm.eval.tables import method_label

    assert method_label(method, nav) == label


def test_experiment_run_names_sort_by_their_method(tmp_path, make_result_run):
    # "<method>@n<N>-seed<S>" sorts like its plain method: CLIPort before Transporter6DoF (paper order)
    c = make_result_run(tmp_path, "c", "cliport@n1-seed0", 1, "map", {"bedroom-sofa-pack-boxes": [1.0]})
    t = make_result_run(tmp_path, "t", "transporter6dof-seed0", 1, "map", {"bedroom-sofa-pack-boxes": [0.0]})
    md = _tables([c, t])["table1_seen_ovmm"].to_markdown()
    assert md.index("CLIPort, seed 0") < md.index("Transporter6DoF, seed 0")


def test_fig5_value_labels_are_spread_apart_and_kept_on_the_axes():
    from lovmm.eval.plots import spread_labels

    # the grid's n = 1 means lay within 7 points: labels 4.5 apart, the lowest at its value
    assert spread_labels([25.6, 28.5, 28.7, 31.9], gap=4.5, lo=1.0, hi=99.0) == pytest.approx([25.6, 30.1, 34.6, 39.1])
    # far apart: each label at its value
    assert spread_labels([10.0, 50.0, 90.0], gap=4.5, lo=1.0, hi=99.0) == [10.0, 50.0, 90.0]
    # a stack near the top is pushed down so the highest stays at 99
    assert spread_labels([97.0, 98.0, 99.5], gap=4.5, lo=1.0, hi=99.0) == pytest.approx([90.0, 94.5, 99.0])
