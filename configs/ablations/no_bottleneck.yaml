# Ablation (paper Table III): the spatial stream without the extra bottleneck blocks.
model:
  stream:
    spatial: {bottleneck: false}
