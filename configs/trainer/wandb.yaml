# Log to Weights & Biases under trainer.default_root_dir (runs/ unless given); offline unless
# WANDB_MODE=online is set.
# The API key, if any, comes from the environment (WANDB_API_KEY), never from a config.
trainer:
  logger:
    class_path: lovmm.models.cli.WandbLogger
    init_args: {project: lovmm}
