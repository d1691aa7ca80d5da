# Baseline CLIPort: two-stream language-conditioned, input crop, no bottleneck, 3-DoF.
model:
  stream:
    spatial: {bottleneck: false}
  crop: {name: input}
  se3: null
