# Log to TensorBoard instead of CSV, under trainer.default_root_dir (runs/ unless given):
#   tensorboard --logdir runs
trainer:
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {name: lovmm}
