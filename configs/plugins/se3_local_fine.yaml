# se3-local SE(3) heads that read the place heights at 160 x 80 (2.5x the tiny model's 64 x 32)
# and average over the window's 8 quarter turns and mirrorings (a CPU-scale option, not the
# paper's head). At 64 x 32 a 6 cm bowl is 4 pixels wide and its tilt is guessed to ~5 degrees;
# at 160 x 80 it is 10 pixels wide. The streams, pick and transport still run at 64 x 32. The
# demo data configs hand the DemoDataModule this fine_shape as place_fine_shape, so every sample
# carries the place image at 160 x 80 too (lovmm.models.heads.SE3LocalHead).
#   lovmm fit --config configs/tiny.yaml --config configs/data/demos_household.yaml \
#     --config configs/plugins/se3_local_fine.yaml
model:
  se3: {name: se3-local, size: 25, widths: [16, 32], hidden: 64, fine_shape: [160, 80], symmetrize: true}
