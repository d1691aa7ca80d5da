# LOVMM-lite: the paper's architecture (CLIP RN50 semantic stream + Transporter ResNet spatial
# stream with bottleneck blocks, CLIP text, SE(3) heads, 320 x 160, k = 36, c = 64, d = 3,
# d' = 24, Adam 1e-4) at slimmer widths than the paper's: residual blocks at a quarter of their
# output width (mid_ratio 0.25), spatial stream 64 ... 512 at strides 1 ... 8 mirrored, a
# 256 -> 16 channel semantic decoder: 20.0 M trained parameters (configs/lovmm.yaml, the paper's
# widths: 347.5 M). It was configs/lovmm.yaml before the paper's widths became the default.
# Needs the OpenAI CLIP RN50 weights in the local cache (`pretrained: openai`); say
# `pretrained: null` in both places for random weights (the run logs it).
#   lovmm fit --config configs/lovmm-lite.yaml --trainer.devices=2 --trainer.strategy=ddp
seed_everything: 0
model:
  stream:
    # the encoders' default widths (stated in the comment above); the same keys as the former
    # lovmm.yaml, so its checkpoints validate against this file
    spatial: {name: transporter-resnet, bottleneck: true}
    semantic: {name: clip-rn50, pretrained: openai, freeze: true}
    text: {name: clip-text, pretrained: openai}
  crop: {name: feature}
  n_rotations: 36
  crop_size: 64
  feature_dim: 3
  se3: {channels: 24}
  image_shape: [320, 160]
  lr: 1.0e-4
  correlation: fft
  precision: auto  # bf16-mixed on CPUs with AMX-BF16 (faster, measured), float32 elsewhere; act() and lovmm fit
data:
  class_path: lovmm.data.datasets.DemoDataModule
  init_args:
    image_shape: ${oc.select:model.image_shape,null}  # demos block-reduced to the model's size as they load
    place_fine_shape: ${oc.select:model.se3.fine_shape,null}  # the finer place image an se3-local head reads, if any
    root: data/demos
    tasks:
      - sofa-pack-boxes
      - sofa-pack-google-group
      - sofa-chair-pack-google-seq
      - sofa-chair-assemble-kits
      - carpet-bed-pack-shapes
      - carpet-bed-put-block-in-bowl
      - carpet-bed-pack-shapes-6dof
      - carpet-bed-put-block-in-bowl-6dof
    n_demos: 100
    sampling: cliport  # CLIPort's multi-task sampling (a task, then an episode, then a step), as the paper trains
    augmentations: [se2, photometric]
    batch_size: 8
    num_workers: 4
trainer:
  max_steps: 600000
  val_check_interval: 10000
  check_val_every_n_epoch: null
  log_every_n_steps: 100
  accelerator: auto
  devices: auto
