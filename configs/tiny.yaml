# CPU-sized LOVMM: small from-scratch encoders, the real MiniLM text encoder, 64 x 32 images,
# 8 rotations, SE(3) heads, learnable synthetic blocks-and-bowls data. Used by the tests;
# learns to pick and place far better than chance in a few minutes on 2 cores.
#   lovmm fit --config configs/tiny.yaml
#   lovmm fit --config configs/tiny.yaml --config configs/ablations/no_bottleneck.yaml
seed_everything: 0
model:
  stream:
    spatial: {name: transporter-resnet, widths: [8, 16, 16, 32], bottleneck: true, n_bottleneck: 2}
    semantic: {name: small-semantic, widths: [8, 16, 32, 32]}
    text: {name: minilm}
  crop: {name: feature}
  n_rotations: 8
  crop_size: 16
  feature_dim: 3
  se3: {channels: 24, window: 3, hidden: 32}
  image_shape: [64, 32]
  lr: 1.0e-3
  correlation: fft
data:
  class_path: lovmm.data.synthetic.SyntheticDataModule
  init_args:
    image_size: [64, 32]
    n_train: 2000
    n_val: 64
    n_blocks: 2
    n_bowls: 2
    colors: [red, green, blue, yellow]
    augmentations: [se2, photometric]
    batch_size: 8
trainer:
  max_steps: 600
  val_check_interval: 200
  check_val_every_n_epoch: null
  limit_val_batches: 8
  log_every_n_steps: 20
