# Baseline Transporter6DoF: image only (no language, no CLIP): the ResNet spatial stream alone,
# with the SE(3) heads.
model:
  stream:
    semantic: null
    text: null
