# Table III: without augmentation.
name: lovmm-no-aug
label: "LOVMM without augmentation (tiny)"
configs: [configs/tiny.yaml, configs/ablations/no_aug.yaml]
