# The learned open-vocabulary pixel embedder (lseg-tiny): LSeg-style training on RGB-D frames of the
# seen scenes only (tasks A-H: bedroom-a, living-room-a), generic household labels, frozen MiniLM text.
#   lovmm fit --config configs/perception/lseg_tiny.yaml
#   lovmm map export-embedder runs/lseg_tiny/version_0/checkpoints/last.ckpt --out lseg_tiny.safetensors
# The weights shipped in src/lovmm/perception/weights/ were made by exactly these two commands.
seed_everything: 0
model:
  class_path: lovmm.perception.module.PixelEmbedderModule
  init_args:
    widths: [24, 48, 64, 96]
    temperature: 0.07
    lr: 3.0e-3
    weight_decay: 1.0e-4
    warmup_steps: 50
    class_balance: 0.5
    text_encoder: minilm
data:
  class_path: lovmm.perception.data.SeenFramesDataModule
  init_args:
    train_seeds: 12
    val_seeds: 2
    frames_per_episode: 24
    batch_size: 16
    seed: 0
    recolor: 0.5
    extra_furniture: 4
trainer:
  max_steps: 500
  val_check_interval: 100
  check_val_every_n_epoch: null
  log_every_n_steps: 25
checkpoint:
  monitor: val/loss
