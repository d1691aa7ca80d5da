# The fine heads with the input crop (the paper's Table III ablation, CLIPort's crop).
name: lovmm-se3fine-inputcrop
label: "LOVMM (tiny, fine se3-local heads, input crop)"
configs: [configs/tiny.yaml, configs/plugins/se3_local_fine.yaml, configs/ablations/input_crop.yaml]
