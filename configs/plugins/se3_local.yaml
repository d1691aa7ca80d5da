# SE(3) heads that read the place image's heights (a CPU-scale option, not the paper's head):
# a small CNN on the 13 x 13 RGB-D window at the place pixel regresses the tool axis and z;
# roll and pitch follow exactly for the place bin's yaw (lovmm.models.heads.SE3LocalHead).
#   lovmm fit --config configs/tiny.yaml --config configs/plugins/se3_local.yaml ...
model:
  se3: {name: se3-local, size: 13, widths: [16, 32], hidden: 64}
