# Ablation (paper Table III): no data augmentation.
data:
  init_args:
    augmentations: [none]
