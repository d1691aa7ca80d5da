# LOVMM tiny whose SE(3) heads read the place image's heights (a CPU-scale option, not the paper's
# correlation heads, which learn no roll or pitch in CPU budgets).
name: lovmm-se3local
label: "LOVMM (tiny, se3-local heads: CNN on the place heights)"
configs: [configs/tiny.yaml, configs/plugins/se3_local.yaml]
