# Baseline Transporter6DoF (Transporter networks with 6-DoF placing, paper §4.3): image only (no
# language, no CLIP), Transporter's ResNet-43 for f_pick, psi and phi, the input observation
# cropped around the pick (Transporter's crop), no bottleneck blocks, the SE(3) heads.
# ResNet-43 (Ravens' ResNet43_8s): a 3x3 stem to 64 channels, stages [64, 64, 64], [128, 128, 128],
# [256, 256, 256], [512, 512, 512] at strides 1, 2, 4, 8 (a conv block and an identity block each),
# then stages of 256, 128, 64 each followed by x2 upsampling and a 16-channel stage at stride 1:
# 9.83 M parameters per network (f_pick 9.83 M, place 20.2 M with the SE(3) heads). These are the
# published widths: they replace those of the config this is merged onto (tiny.yaml too).
model:
  stream:
    spatial:
      widths: [64, 128, 256, 512]
      decoder_widths: [256, 128, 64, 16]
      mid_ratio: 1.0
      bottleneck: false
    semantic: null
    text: null
  crop: {name: input}
