# LOVMM at the tiny CPU widths (configs/tiny.yaml): the paper's model, smaller.
name: lovmm
label: "LOVMM (tiny)"
configs: [configs/tiny.yaml]
