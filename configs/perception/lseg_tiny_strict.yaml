# The ablation of the pixel embedder's data: the seen scenes exactly as they are (no extra furniture
# placed in their rooms), so no training frame shows a table, sink, dresser or basket.
#   lovmm fit --config configs/perception/lseg_tiny.yaml --config configs/perception/lseg_tiny_strict.yaml
data:
  init_args:
    extra_furniture: 0
