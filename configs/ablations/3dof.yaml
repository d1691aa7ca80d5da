# Ablation (paper Table III): no SE(3) heads; the place is SE(2), z comes from the heightmap
# and roll = pitch = 0.
model:
  se3: null
