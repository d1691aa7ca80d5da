# Log to TensorBoard instead of CSV: tensorboard --logdir runs
trainer:
  logger:
    class_path: lightning.pytorch.loggers.TensorBoardLogger
    init_args: {save_dir: runs, name: lovmm}
