# The spatial stream from the example plugin package (pip install -e ./plugins): a timm
# resnet18 trunk (random init) with a skip-connected decoder, instead of the Transporter ResNet.
model:
  stream:
    spatial: {name: timm-spatial, backbone: resnet18, depth: 3, decoder_width: 32}
