# Log to Weights & Biases; offline (files under ./wandb) unless WANDB_MODE=online is set.
# The API key, if any, comes from the environment (WANDB_API_KEY), never from a config.
trainer:
  logger:
    class_path: lovmm.models.cli.WandbLogger
    init_args: {project: lovmm, save_dir: runs}
