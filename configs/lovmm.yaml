# LOVMM at paper scale (paper §3.3, SPEC.md §2): the two-stream model of CLIPort at CLIPort's
# widths plus the paper's bottleneck blocks, SE(3) heads, 320 x 160 heightmaps, k = 36 rotations,
# feature crop c = 64, d = 3, SE(3) heads d' = 24, Adam 1e-4, 600K steps, multi-task on the
# demos of the eight seen tasks with SE(2) + photometric augmentation.
#   spatial: CLIPort's Transporter ResNet (ResNet-43 blocks [f, f, f], mid_ratio 1.0; encoder 64 ...
#            1024 at strides 1 ... 16, decoder 512 ... 32) + the paper's bottleneck blocks: 2 ResNet
#            bottleneck blocks (1x1 1024 -> 256, 3x3 256, 1x1 256 -> 1024) at stride 16. The paper
#            gives no widths; blocks of Transporter's [1024, 1024, 1024] kind would add 69 M trained
#            parameters and take a training step to 6.9 GB (measured, bf16), over the 6 GB this
#            project allows itself (issue 12).
#   semantic: CLIP RN50 trunk (frozen) + CLIPort's LingUNet decoder (3x3 2048 -> 1024 at stride 32,
#            up levels 512, 256, 128 with the trunk's skips, then 64, 32, 16), 1024-d CLIP text;
#   lateral fusion at CLIPort's levels (same strides; none at stride 32).
# Trained parameters: f_pick 94.8 M, place (psi, phi, SE(3) heads) 190.2 M; CLIPort's own
# 92.3 M + 184.7 M (configs/baselines/cliport.yaml builds 92.6 M + 185.2 M). The lighter model the
# project used before is configs/lovmm-lite.yaml (20.0 M).
# Needs the OpenAI CLIP RN50 weights in the local cache (`pretrained: openai`); say
# `pretrained: null` in both places for random weights (the run logs it).
#   lovmm fit --config configs/lovmm.yaml --trainer.devices=2 --trainer.strategy=ddp
seed_everything: 0
model:
  stream:
    spatial:
      name: transporter-resnet
      widths: [64, 128, 256, 512, 1024]
      decoder_widths: [512, 256, 128, 64, 32]
      mid_ratio: 1.0
      bottleneck: true
      n_bottleneck: 2
      bottleneck_mid_ratio: 0.25  # ResNet bottleneck blocks 1024 -> 256 -> 1024 (see above)
    semantic:
      name: clip-rn50
      pretrained: openai
      freeze: true
      decoder: lingunet
      decoder_widths: [1024, 512, 256, 128, 64, 32, 16]
    text: {name: clip-text, pretrained: openai}
    lateral: same-stride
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
