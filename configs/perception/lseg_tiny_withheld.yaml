# lseg-tiny-withheld: lseg-tiny trained the same way (configs/perception/lseg_tiny.yaml: same data seed,
# frames, extra furniture, 500 steps) with the fixtures and containers that only the unseen scenes have
# withheld from its labels (lovmm.perception.data.WITHHELD_UNSEEN): their pixels are ignored (no loss)
# and the extra furniture builds no piece that would show one, so the embedder can find them only
# through the frozen text encoder's similarity.
#   lovmm fit --config configs/perception/lseg_tiny.yaml --config configs/perception/lseg_tiny_withheld.yaml
#   lovmm map export-embedder runs/lseg_tiny+lseg_tiny_withheld/version_0/checkpoints/best-500.ckpt \
#       --out src/lovmm/perception/weights/lseg_tiny_withheld.safetensors
data:
  init_args:
    withheld: [sink, dresser, basket, washing machine, dryer, toilet, mirror, shelf]
