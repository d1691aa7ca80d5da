"""`lovmm map build|show|export-embedder` through the real command entry point."""

from __future__ import annotations

import json

from lovmm.cli import main
from lovmm.core.grid import GridMap


def test_build_then_show_with_a_query(tmp_path, capsys):
    out = tmp_path / "room.npz"
    assert main(["map", "build", "--scene", "test-room", "--out", str(out), "--cell", "0.1", "--spacing", "0.9",
                 "--embedder", "semantic"]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    grid = GridMap.load(out)
    assert grid.cell_size == 0.1 and info["frames"] == grid.meta["n_frames"] > 0
    assert info["oracle"] is True and grid.meta["embedder_info"]["oracle"] is True
    png = tmp_path / "room.png"
    assert main(["map", "show", str(out), "--query", "sofa", "--out", str(png)]) == 0
    shown = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert shown["referent"] == "sofa" and abs(shown["center"][0] - 0.35) < 0.15
    assert isinstance(shown["aimed"], bool) and len(shown["standing_pose"]) == 3
    plain = tmp_path / "plain.png"
    assert main(["map", "show", str(out), "--out", str(plain)]) == 0 and plain.stat().st_size > 1000
    labels = tmp_path / "labels.png"
    assert main(["map", "show", str(out), "--labels", "--out", str(labels)]) == 0
    assert labels.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_default_embedder_is_the_learned_one(tmp_path, capsys):
    out = tmp_path / "room.npz"
    assert main(["map", "build", "--scene", "test-room", "--out", str(out), "--cell", "0.1", "--spacing", "3"]) == 0
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    grid = GridMap.load(out)
    assert info["embedder"] == {"name": "lseg-tiny", "weights": None} and info["oracle"] is False
    assert grid.meta["embedder_info"]["sha256"] and "bedroom-a" in grid.meta["embedder_info"]["trained_on"]


def test_errors_are_one_line(tmp_path, capsys):
    assert main(["map", "show", str(tmp_path / "none.npz"), "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("lovmm map: error:") and "does not exist" in err[0]
    assert main(["map", "build", "--scene", "no-such-scene", "--out", str(tmp_path / "m.npz")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no-such-scene" in err[0] and "test-room" in err[0]
    assert main(["map", "build", "--scene", "test-room", "--out", str(tmp_path / "m.txt")]) == 2
    assert ".npz" in capsys.readouterr().err
    assert main(["map", "build", "--scene", "test-room", "--out", str(tmp_path / "m.npz"), "--embedder", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown map embedder 'nope'" in err and "semantic" in err and "lseg-tiny" in err
    assert main(["map", "build", "--scene", "test-room", "--out", str(tmp_path / "m.npz"), "--embedder", "semantic:x"]) == 2
    assert "takes no weights path" in capsys.readouterr().err
    assert main(["map", "export-embedder", str(tmp_path / "none.ckpt"), "--out", str(tmp_path / "w.safetensors")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "do not exist" in err[0]
    assert main(["map", "export-embedder", str(tmp_path / "none.ckpt"), "--out", str(tmp_path / "w.bin")]) == 2
    assert ".safetensors" in capsys.readouterr().err


def test_show_with_an_unmatched_query_is_one_line(room_map, tmp_path, capsys):
    path = room_map.save(tmp_path / "room.npz")
    assert main(["map", "show", str(path), "--query", "refrigerator", "--out", str(tmp_path / "q.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "refrigerator" in err[0] and err[0].startswith("lovmm map: error:")
    assert not (tmp_path / "q.png").exists()
