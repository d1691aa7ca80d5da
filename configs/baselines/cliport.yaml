# Baseline CLIPort: two-stream language-conditioned, input crop, no bottleneck, 3-DoF. Merged onto
# configs/lovmm.yaml it is CLIPort at its published widths (f_pick 92.6 M trained parameters, place
# 185.2 M; CLIPort's own 92.3 M and 184.7 M); merged onto tiny.yaml, the same changes at tiny size.
model:
  stream:
    spatial: {bottleneck: false}
  crop: {name: input}
  se3: null
