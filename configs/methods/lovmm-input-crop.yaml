# Table III: the input crop (CLIPort's) instead of the feature crop.
name: lovmm-input-crop
label: "LOVMM with input crop (tiny)"
configs: [configs/tiny.yaml, configs/ablations/input_crop.yaml]
