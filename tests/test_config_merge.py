"""The one config merge (lovmm.config.merge_configs): what `lovmm fit`, eval, sweeps and benchmarks read."""

from __future__ import annotations

from pathlib import Path

import pytest

from lovmm.config import ConfigError, load_yaml_config, merge_configs
from lovmm.models.cli import main as fit_main
from lovmm.models.cli import prepare_argv

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
TINY = str(CONFIGS / "tiny.yaml")


def test_an_override_states_only_what_it_changes_even_inside_plugin_specs():
    base = {"model": {"stream": {"spatial": {"name": "a", "widths": [1], "bottleneck": True}}, "se3": {"window": 3}}}
    merged = merge_configs([base, {"model": {"stream": {"spatial": {"bottleneck": False}}, "se3": None}}])
    assert merged["model"]["stream"]["spatial"] == {"name": "a", "widths": [1], "bottleneck": False}
    assert merged["model"]["se3"] is None
    # lists and scalars are replaced, a mapping over null is taken as it is
    assert merge_configs([base, {"model": {"stream": {"spatial": {"widths": [2, 3]}}}}])["model"]["stream"]["spatial"]["widths"] == [2, 3]
    assert merge_configs([{"se3": None}, {"se3": {"window": 5}}]) == {"se3": {"window": 5}}
    assert base["model"]["stream"]["spatial"]["bottleneck"] is True  # inputs untouched


def test_a_new_plugin_name_or_class_path_replaces_the_old_mapping():
    base = {"model": {"stream": {"spatial": {"name": "a", "widths": [1]}, "text": {"name": "t"}}}}
    replaced = merge_configs([base, {"model": {"stream": {"spatial": {"name": "b", "depth": 3}}}}])
    assert replaced["model"]["stream"] == {"spatial": {"name": "b", "depth": 3}, "text": {"name": "t"}}
    assert list(replaced["model"]["stream"]) == ["spatial", "text"]  # keys keep their place
    data = merge_configs([{"data": {"class_path": "x.A", "init_args": {"n": 1}}}, {"data": {"class_path": "x.B"}}])
    assert data == {"data": {"class_path": "x.B"}}
    same = merge_configs([{"data": {"class_path": "x.A", "init_args": {"n": 1, "m": 2}}},
                          {"data": {"class_path": "x.A", "init_args": {"m": 3}}}])
    assert same == {"data": {"class_path": "x.A", "init_args": {"n": 1, "m": 3}}}


def test_tiny_with_the_timm_plugin_builds_the_plugin_alone():
    merged = merge_configs([TINY, CONFIGS / "plugins" / "timm_spatial.yaml"])
    assert merged["model"]["stream"]["spatial"] == load_yaml_config(CONFIGS / "plugins/timm_spatial.yaml")["model"]["stream"]["spatial"]
    assert merged["model"]["stream"]["semantic"]["name"] == "small-semantic"  # the rest of tiny stays


def test_interpolations_are_resolved_over_the_merged_config():
    data = {"data": {"init_args": {"image_shape": "${oc.select:model.image_shape,null}", "root": "${paths.demos}"}}}
    merged = merge_configs([{"paths": {"demos": "/d"}}, data, {"model": {"image_shape": [64, 32]}}])
    assert merged["data"]["init_args"] == {"image_shape": [64, 32], "root": "/d"}
    alone = merge_configs([{"paths": {"demos": "/d"}}, data])
    assert alone["data"]["init_args"]["image_shape"] is None
    assert merge_configs([data], resolve=False)["data"]["init_args"]["root"] == "${paths.demos}"
    with pytest.raises(ConfigError, match=r"^config value data.init_args.root cannot be resolved: .*paths.demos"):
        merge_configs([data])


def test_the_demo_configs_follow_the_model_resolution():
    for name in ("demos_two_tasks", "demos_seen", "demos_on_the_fly"):
        tiny = merge_configs([TINY, CONFIGS / "data" / f"{name}.yaml"])
        assert tiny["data"]["init_args"]["image_shape"] == [64, 32], name
        paper = merge_configs([CONFIGS / "lovmm.yaml", CONFIGS / "data" / f"{name}.yaml"])
        assert paper["data"]["init_args"]["image_shape"] == [320, 160], name


@pytest.mark.parametrize(
    "text, match",
    [
        ("model:\n  stream: {spatial: [1, 2\n", r"^config .*bad.yaml is not valid YAML: "),
        ("- a\n- b\n", r"^config .*bad.yaml must hold a mapping .* not list$"),
        ("just text\n", r"^config .*bad.yaml must hold a mapping .* not str$"),
        ("model: {n: '${'}\n", r"^config .*bad.yaml cannot be merged at model.n: "),
    ],
)
def test_bad_files_are_one_config_error_line(tmp_path, text, match):
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ConfigError, match=match) as info:
        merge_configs([TINY, bad])
    assert "\n" not in str(info.value)


def test_missing_and_empty_files(tmp_path):
    with pytest.raises(ConfigError, match="nope.yaml does not exist"):
        merge_configs([tmp_path / "nope.yaml"])
    (tmp_path / "empty.yaml").write_text("# nothing\n")
    assert merge_configs([tmp_path / "empty.yaml"]) == {}
    with pytest.raises(ConfigError, match="not int"):
        merge_configs([3])


def test_fit_prints_one_error_line_for_a_malformed_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("model: [1, 2\n")
    assert fit_main(["fit", "--config", TINY, "--config", str(bad)]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith("lovmm fit: error: config ") and "not valid YAML" in err[0]


def test_prepare_argv_folds_files_inline_configs_and_dotted_overrides_in_order(tmp_path):
    args = prepare_argv(
        ["fit", "--trainer.max_steps=3", "--config", TINY, "--config", "{model: {stream: {text: {name: none}}}}",
         "--model.stream.spatial.bottleneck=false", "--model.lr", "0.5"],
        str(tmp_path),
    )
    assert args.argv[:4] == ["fit", "--trainer.max_steps=3", "--config", str(tmp_path / "config.yaml")]
    assert args.argv[4:] == ["--model.lr", "0.5"]  # typed by LightningCLI, not folded
    merged = load_yaml_config(tmp_path / "config.yaml")
    assert merged["model"]["stream"]["spatial"]["bottleneck"] is False
    assert merged["model"]["stream"]["spatial"]["widths"] == [8, 16, 16, 32]
    assert merged["model"]["stream"]["text"] == {"name": "none"}
    assert args.names == ["tiny"] and args.model_given and args.root_dir == "runs"


def test_default_root_dir_places_the_loggers(tmp_path):
    args = prepare_argv(["fit", "--config", TINY, "--trainer.default_root_dir", str(tmp_path / "d")], str(tmp_path))
    assert args.root_dir == str(tmp_path / "d")
    args = prepare_argv(["fit", "--config", TINY, "--config", str(CONFIGS / "trainer/tensorboard.yaml"),
                         "--config", "{trainer: {default_root_dir: elsewhere}}"], str(tmp_path))
    assert args.root_dir == "elsewhere"
    logger = load_yaml_config(tmp_path / "config.yaml")["trainer"]["logger"]
    assert logger["init_args"] == {"name": "lovmm", "save_dir": "elsewhere"}


def test_a_model_image_shape_override_reaches_the_data_config_that_follows_it(tmp_path):
    args = prepare_argv(["fit", "--config", TINY, "--config", str(CONFIGS / "data/demos_two_tasks.yaml"),
                         "--model.image_shape=[320, 160]"], str(tmp_path))
    merged = load_yaml_config(tmp_path / "config.yaml")
    assert merged["model"]["image_shape"] == [320, 160] and merged["data"]["init_args"]["image_shape"] == [320, 160]
    assert not any(a.startswith("--model.image_shape") for a in args.argv)


def test_model_from_configs_builds_what_lovmm_fit_trains(tmp_path):
    from lovmm.models import LOVMMModule, model_from_configs

    model = model_from_configs([TINY, str(CONFIGS / "plugins/timm_spatial.yaml")])
    assert isinstance(model, LOVMMModule) and tuple(model.image_shape) == (64, 32)
    assert all(type(s.spatial).__name__ == "TimmSpatialEncoder" for s in (model.pick.stream, model.place.query, model.place.key))
    (tmp_path / "data.yaml").write_text("data:\n  init_args: {batch_size: 2}\n")
    with pytest.raises(ConfigError, match=r"data.yaml have no 'model' section"):
        model_from_configs([str(tmp_path / "data.yaml")])
    (tmp_path / "typo.yaml").write_text("model:\n  n_rotatoins: 8\n")
    with pytest.raises(ConfigError, match=r"unknown key\(s\) n_rotatoins; LOVMMModule takes"):
        model_from_configs([TINY, str(tmp_path / "typo.yaml")])
