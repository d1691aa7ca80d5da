# The se3-local heads reading the place heights at 160 x 80, averaged over the window's quarter turns
# and mirrorings; the rest of the model at 64 x 32. Table I v4's LOVMM.
name: lovmm-se3fine
label: "LOVMM (tiny, se3-local heads on the place heights at 160 x 80, symmetrized)"
configs: [configs/tiny.yaml, configs/plugins/se3_local_fine.yaml]
