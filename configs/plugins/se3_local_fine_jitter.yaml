# se3_local_fine.yaml with the head's window centre jittered in training: each sample's window is
# cut up to 3 fine pixels (about 2 cm) off the place pixel along each axis, labels unchanged. In the
# model the window sits under the 64 x 32 pixel's centre (up to 1.25 fine pixels off the true place)
# and at test under the pixel the transport chose (one model pixel is 2.5 fine pixels), so the
# head should not depend on the exact centring it trained with. A CPU-scale option, not the paper's.
#   lovmm fit --config configs/tiny.yaml --config configs/data/demos_household.yaml \
#     --config configs/plugins/se3_local_fine_jitter.yaml
model:
  se3: {name: se3-local, size: 25, widths: [16, 32], hidden: 64, fine_shape: [160, 80], symmetrize: true, jitter: 3}
