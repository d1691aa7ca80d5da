"""Every config parses; each ablation and baseline changes the model exactly as it says."""

from __future__ import annotations

from pathlib import Path

import pytest

from lovmm.config import ConfigError, load_yaml_config, merge_configs
from lovmm.models.cli import instantiate, prepare_argv

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"
TINY = str(CONFIGS / "tiny.yaml")


def trainable(module) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


def spatial_encoders(model) -> list:
    return [s.spatial for s in (model.pick.stream, model.place.query, model.place.key)]


@pytest.fixture(scope="module")
def tiny():
    return instantiate([TINY])


def test_dotted_overrides_into_dict_arguments_are_typed(tmp_path):
    argv, names, model_given, _ = prepare_argv(
        ["fit", "--config", TINY, "--model.stream.spatial.bottleneck=false", "--trainer.max_steps=3"], str(tmp_path)
    )
    merged = load_yaml_config(argv[2])
    assert merged["model"]["stream"]["spatial"]["bottleneck"] is False
    assert argv[3:] == ["--trainer.max_steps=3"] and names == ["tiny"] and model_given
    with pytest.raises(ConfigError, match="does not exist"):
        prepare_argv(["fit", "--config", str(tmp_path / "nope.yaml")], str(tmp_path))


@pytest.mark.parametrize("path", sorted(p.relative_to(CONFIGS).as_posix() for p in CONFIGS.rglob("*.yaml") if p.parts[-2] != "sweeps"))
def test_every_config_is_a_mapping_of_known_sections(path):
    cfg = load_yaml_config(CONFIGS / path)
    assert set(cfg) <= {"seed_everything", "model", "data", "trainer", "checkpoint", "ckpt_path"}, path
    merge_configs([CONFIGS / "tiny.yaml", cfg])  # its interpolations resolve beside a model config


def test_tiny_is_the_full_lovmm_architecture(tiny):
    model = tiny.model
    assert all(e is not None and e.bottleneck is not None for e in spatial_encoders(model))
    assert model.pick.stream.semantic is not None and model.text.dim == 384
    assert type(model.place.crop).__name__ == "FeatureCrop"
    assert model.place.se3 is not None and model.n_rotations == 8
    assert type(tiny.datamodule).__name__ == "SyntheticDataModule"
    assert type(tiny.datamodule.train_set.augment).__name__ == "Compose"


def test_no_bottleneck_drops_the_bottleneck_blocks(tiny):
    model = instantiate([TINY, str(CONFIGS / "ablations/no_bottleneck.yaml")]).model
    assert all(e.bottleneck is None for e in spatial_encoders(model))
    assert trainable(model) < trainable(tiny.model)
    assert model.place.se3 is not None and type(model.place.crop).__name__ == "FeatureCrop"


def test_input_crop_changes_only_the_crop(tiny):
    model = instantiate([TINY, str(CONFIGS / "ablations/input_crop.yaml")]).model
    assert type(model.place.crop).__name__ == "InputCrop"
    assert trainable(model) == trainable(tiny.model)


def test_3dof_has_no_se3_head(tiny):
    model = instantiate([TINY, str(CONFIGS / "ablations/3dof.yaml")]).model
    assert model.place.se3 is None and tiny.model.place.se3 is not None
    assert trainable(model) < trainable(tiny.model)
    assert all(e.bottleneck is not None for e in spatial_encoders(model))


def test_no_aug_changes_only_the_data(tiny):
    cli = instantiate([TINY, str(CONFIGS / "ablations/no_aug.yaml")])
    assert type(cli.datamodule.train_set.augment).__name__ == "NoAugmentation"
    assert trainable(cli.model) == trainable(tiny.model)


def test_cliport_baseline(tiny):
    model = instantiate([TINY, str(CONFIGS / "baselines/cliport.yaml")]).model
    assert type(model.place.crop).__name__ == "InputCrop"
    assert model.place.se3 is None
    assert all(e.bottleneck is None for e in spatial_encoders(model))
    assert model.pick.stream.semantic is not None and model.text.dim > 0  # still two-stream, language


def test_transporter6dof_baseline(tiny):
    model = instantiate([TINY, str(CONFIGS / "baselines/transporter6dof.yaml")]).model
    assert model.text.dim == 0 and type(model.text).__name__ == "NoTextEncoder"
    assert all(s.semantic is None for s in (model.pick.stream, model.place.query, model.place.key))
    assert model.place.se3 is not None
    assert sum(p.numel() for p in model.parameters()) < trainable(tiny.model)


def test_plugin_config_uses_the_timm_encoder():
    model = instantiate([TINY, str(CONFIGS / "plugins/timm_spatial.yaml")]).model
    assert all(type(e).__name__ == "TimmSpatialEncoder" for e in spatial_encoders(model))


def test_paper_config_values():
    cfg = load_yaml_config(CONFIGS / "lovmm.yaml")
    m = cfg["model"]
    assert m["stream"]["semantic"] == {"name": "clip-rn50", "pretrained": "openai", "freeze": True}
    assert m["stream"]["text"]["name"] == "clip-text" and m["stream"]["text"]["pretrained"] == "openai"
    assert m["stream"]["spatial"]["bottleneck"] is True
    assert (m["n_rotations"], m["crop_size"], m["feature_dim"], m["se3"]["channels"]) == (36, 64, 3, 24)
    assert m["image_shape"] == [320, 160] and m["lr"] == pytest.approx(1e-4)
    assert cfg["trainer"]["max_steps"] == 600_000
    assert cfg["data"]["init_args"]["augmentations"] == ["se2", "photometric"]
    assert len(cfg["data"]["init_args"]["tasks"]) == 8


@pytest.mark.parametrize(
    "override", ["", "ablations/no_bottleneck.yaml", "ablations/3dof.yaml", "baselines/cliport.yaml", "baselines/transporter6dof.yaml"]
)
def test_paper_config_and_overrides_parse(override, capsys):
    from lovmm.models.cli import main

    args = ["fit", "--config", str(CONFIGS / "lovmm.yaml")]
    if override:
        args += ["--config", str(CONFIGS / override)]
    assert main(args + ["--print_config"]) == 0
    printed = capsys.readouterr().out
    assert "n_rotations: 36" in printed
    if override == "baselines/cliport.yaml":
        assert "name: input" in printed and "se3: null" in printed


@pytest.mark.slow
@pytest.mark.parametrize("override", ["", "ablations/no_bottleneck.yaml", "ablations/3dof.yaml", "baselines/transporter6dof.yaml"])
def test_paper_scale_models_build_with_random_weights(override, tmp_path):
    random = tmp_path / "random.yaml"
    random.write_text(
        "model:\n  stream:\n    semantic: {pretrained: null}\n    text: {pretrained: null}\n"
        "data:\n  class_path: lovmm.data.synthetic.SyntheticDataModule\n  init_args: {n_train: 4, n_val: 4}\n"
    )
    configs = [str(CONFIGS / "lovmm.yaml"), str(random)] + ([str(CONFIGS / override)] if override else [])
    full = instantiate([str(CONFIGS / "lovmm.yaml"), str(random)]).model
    model = instantiate(configs).model
    assert model.n_rotations == 36 and model.place.crop_size == 64
    if override:
        assert trainable(model) < trainable(full)
