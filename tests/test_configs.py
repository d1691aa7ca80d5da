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


@pytest.mark.parametrize("path", sorted(p.relative_to(CONFIGS).as_posix() for p in CONFIGS.rglob("*.yaml") if p.parts[-2] not in ("experiments", "methods")))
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
    assert model.place.se3 is not None and type(model.place.crop).__name__ == "InputCrop"
    # the published ResNet-43, whatever the base config's widths
    assert trainable(model.pick) == pytest.approx(ravens_resnet43_params(6, 1), rel=0.01)


def test_plugin_config_uses_the_timm_encoder():
    model = instantiate([TINY, str(CONFIGS / "plugins/timm_spatial.yaml")]).model
    assert all(type(e).__name__ == "TimmSpatialEncoder" for e in spatial_encoders(model))


def test_paper_config_values():
    cfg = load_yaml_config(CONFIGS / "lovmm.yaml")
    m = cfg["model"]
    sem, sp = m["stream"]["semantic"], m["stream"]["spatial"]
    assert (sem["name"], sem["pretrained"], sem["freeze"], sem["decoder"]) == ("clip-rn50", "openai", True, "lingunet")
    assert sem["decoder_widths"] == [1024, 512, 256, 128, 64, 32, 16]  # CLIPort's LingUNet
    assert sp["widths"] == [64, 128, 256, 512, 1024] and sp["decoder_widths"] == [512, 256, 128, 64, 32]
    assert sp["mid_ratio"] == 1.0 and sp["bottleneck"] is True  # Transporter's [f, f, f] blocks
    assert (sp["n_bottleneck"], sp["bottleneck_mid_ratio"]) == (2, 0.25)  # + 2 ResNet bottleneck blocks
    assert m["stream"]["text"]["name"] == "clip-text" and m["stream"]["text"]["pretrained"] == "openai"
    assert m["stream"]["lateral"] == "same-stride"
    assert (m["n_rotations"], m["crop_size"], m["feature_dim"], m["se3"]["channels"]) == (36, 64, 3, 24)
    assert m["image_shape"] == [320, 160] and m["lr"] == pytest.approx(1e-4)
    assert m["precision"] == "auto"
    assert cfg["trainer"]["max_steps"] == 600_000
    assert cfg["data"]["init_args"]["augmentations"] == ["se2", "photometric"]
    assert len(cfg["data"]["init_args"]["tasks"]) == 8


# --- trained parameters against the references -----------------------------------------------------
#
# CLIPort (SPEC.md §6, its reference implementation): pick 92.3 M, place 184.7 M trained parameters
# (the frozen CLIP towers not counted). Transporter's networks are Ravens' ResNet43_8s, counted here
# from its architecture: Keras Conv2D layers with biases, no batch norm; a 3x3 stem to 64 channels;
# stages of a conv block (1x1 f1, 3x3 f2, 1x1 f3, projected shortcut) and an identity block
# (1x1, 3x3, 1x1) with filters [64]*3, [128]*3, [256]*3, [512]*3, then [256]*3, [128]*3, [64]*3
# (each followed by x2 upsampling) and [16, 16, out] at stride 1 (out = 1 for attention, 3 for
# the transport key and query). The additions the paper makes are counted from their definition:
# the bottleneck blocks (identity blocks at the lowest resolution, here 1024 channels) and the SE(3)
# heads (1x1 projections to d' = 24 and three MLPs over 8-channel 7 x 7 windows).


def _conv(i: int, o: int, k: int, bias: bool = True) -> int:
    return i * o * k * k + (o if bias else 0)


def _identity_block(f1: int, f2: int, f3: int) -> int:
    return _conv(f3, f1, 1) + _conv(f1, f2, 3) + _conv(f2, f3, 1)


def _conv_block(i: int, f1: int, f2: int, f3: int) -> int:
    return _conv(i, f1, 1) + _conv(f1, f2, 3) + _conv(f2, f3, 1) + _conv(i, f3, 1)


def ravens_resnet43_params(in_channels: int, out_dim: int) -> int:
    n, prev = _conv(in_channels, 64, 3), 64
    for f in (64, 128, 256, 512, 256, 128, 64):
        n += _conv_block(prev, f, f, f) + _identity_block(f, f, f)
        prev = f
    return n + _conv_block(prev, 16, 16, out_dim) + _identity_block(16, 16, out_dim)


def se3_head_params(in_channels: int = 16, channels: int = 24, window: int = 7, hidden: int = 128) -> int:
    group = channels // 3
    mlp = (group * window * window + 1) * hidden + (hidden + 1) * hidden + hidden + 1
    return 2 * _conv(in_channels, channels, 1) + 3 * mlp


CLIPORT_M = {"pick": 92.3, "place": 184.7}
# lovmm.yaml: 2 ResNet bottleneck blocks (1x1 1024 -> 256, 3x3 256, 1x1 256 -> 1024) at stride 16
BOTTLENECK_1024 = 2 * _identity_block(256, 256, 1024)
REFERENCE_M = {
    "cliport": CLIPORT_M,
    "lovmm": {"pick": CLIPORT_M["pick"] + BOTTLENECK_1024 / 1e6,
              "place": CLIPORT_M["place"] + (2 * BOTTLENECK_1024 + se3_head_params()) / 1e6},
    "transporter6dof": {"pick": ravens_resnet43_params(6, 1) / 1e6,
                        "place": (2 * ravens_resnet43_params(6, 3) + se3_head_params()) / 1e6},
}
# lovmm-lite is the former configs/lovmm.yaml, unchanged: its count at the commit before the paper's
# widths became the default (LOVMMModule of that file, random CLIP weights)
LITE_TRAINABLE = 20_038_826
PAPER_CONFIGS = {
    "lovmm": ["lovmm.yaml"],
    "lovmm-lite": ["lovmm-lite.yaml"],
    "cliport": ["lovmm.yaml", "baselines/cliport.yaml"],
    "transporter6dof": ["lovmm.yaml", "baselines/transporter6dof.yaml"],
}


def paper_model_on_meta(name: str):
    """The LOVMMModule of a paper-scale config, random weights, on the meta device (no memory)."""
    import torch

    from lovmm.models.modules import LOVMMModule

    model_cfg = merge_configs([CONFIGS / f for f in PAPER_CONFIGS[name]])["model"]
    for part in ("semantic", "text"):
        if isinstance(model_cfg["stream"].get(part), dict):
            model_cfg["stream"][part]["pretrained"] = None
    with torch.device("meta"):
        return LOVMMModule(**model_cfg)


@pytest.mark.parametrize("name", ["lovmm", "cliport", "transporter6dof"])
def test_trained_parameters_match_the_reference_within_10_percent(name):
    model = paper_model_on_meta(name)
    ours = {"pick": trainable(model.pick) / 1e6, "place": trainable(model.place) / 1e6}
    assert trainable(model.text) == 0  # the frozen CLIP towers are not trained
    for part, ref in REFERENCE_M[name].items():
        assert abs(ours[part] - ref) <= 0.10 * ref, f"{name} {part}: {ours[part]:.2f} M trained, reference {ref:.2f} M"
    assert trainable(model) == sum(trainable(m) for m in (model.pick, model.place))


def test_lite_is_the_former_paper_config_and_much_smaller():
    lite, paper = paper_model_on_meta("lovmm-lite"), paper_model_on_meta("lovmm")
    assert trainable(lite) == LITE_TRAINABLE
    assert trainable(paper) > 10 * trainable(lite)


def test_paper_scale_baselines_are_the_published_architectures():
    cliport, t6 = paper_model_on_meta("cliport"), paper_model_on_meta("transporter6dof")
    assert type(cliport.place.crop).__name__ == "InputCrop" and cliport.place.se3 is None
    assert all(e.bottleneck is None for e in spatial_encoders(cliport))
    sem = cliport.pick.stream.semantic
    assert sem.decoder_channels == (1024, 512, 256, 128, 64, 32, 16) and type(sem.decoder).__name__ == "LingUNetDecoder"
    assert cliport.pick.stream.lateral_levels[0] is None  # no lateral fusion at stride 32, as CLIPort
    assert type(t6.place.crop).__name__ == "InputCrop" and t6.place.se3 is not None
    assert t6.text.dim == 0 and all(s.semantic is None for s in (t6.pick.stream, t6.place.query, t6.place.key))
    assert all(e.bottleneck is None and e.decoder_channels == (512, 256, 128, 64, 16) for e in spatial_encoders(t6))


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


def test_se3_local_swaps_only_the_se3_heads(tiny):
    model = instantiate([TINY, str(CONFIGS / "plugins/se3_local.yaml")]).model
    assert type(model.place.se3).__name__ == "SE3LocalHead" and type(tiny.model.place.se3).__name__ == "SE3Head"
    assert type(model.place.crop).__name__ == "FeatureCrop" and model.n_rotations == tiny.model.n_rotations
    # the same streams; only the heads differ (the correlation heads' 1x1 projections and MLPs go)
    streams = lambda m: sum(p.numel() for p in m.place.query.parameters()) + sum(p.numel() for p in m.pick.parameters())
    assert streams(model) == streams(tiny.model)


def test_se3_local_fine_hands_its_fine_shape_to_the_demo_data(tiny, tmp_path):
    """configs/plugins/se3_local_fine.yaml: the head reads the place image at 160 x 80, and the demo
    data config passes that size to the DemoDataModule; with the paper heads it passes none."""
    household = str(CONFIGS / "data/demos_household.yaml")
    fine = merge_configs([TINY, household, str(CONFIGS / "plugins/se3_local_fine.yaml")])
    assert fine["data"]["init_args"]["place_fine_shape"] == [160, 80]
    assert fine["model"]["se3"]["fine_shape"] == [160, 80] and fine["model"]["se3"]["symmetrize"] is True
    for other in ([], [str(CONFIGS / "baselines/cliport.yaml")]):
        cfg = merge_configs([TINY, household, *other])
        assert cfg["data"]["init_args"]["place_fine_shape"] is None
    model = instantiate([TINY, str(CONFIGS / "plugins/se3_local_fine.yaml")]).model
    assert model.place_fine_shape == (160, 80) and tiny.model.place_fine_shape is None


def test_se3_local_fine_jitter_is_the_fine_heads_with_a_jittered_window(tiny):
    """configs/plugins/se3_local_fine_jitter.yaml changes only the head's training jitter; merged with
    the input-crop ablation, only the crop changes on top of that."""
    fine = merge_configs([TINY, str(CONFIGS / "plugins/se3_local_fine.yaml")])
    jit = merge_configs([TINY, str(CONFIGS / "plugins/se3_local_fine_jitter.yaml")])
    assert jit["model"]["se3"] == {**fine["model"]["se3"], "jitter": 3}
    model = instantiate([TINY, str(CONFIGS / "plugins/se3_local_fine_jitter.yaml")]).model
    assert model.place.se3.jitter == 3 and model.place_fine_shape == (160, 80)
    crop = instantiate([TINY, str(CONFIGS / "plugins/se3_local_fine.yaml"), str(CONFIGS / "ablations/input_crop.yaml")]).model
    assert type(crop.place.crop).__name__ == "InputCrop" and crop.place.se3.fine_shape == (160, 80)
