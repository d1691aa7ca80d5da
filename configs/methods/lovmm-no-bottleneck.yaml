# Table III: without the extra bottleneck.
name: lovmm-no-bottleneck
label: "LOVMM without the extra bottleneck (tiny)"
configs: [configs/tiny.yaml, configs/ablations/no_bottleneck.yaml]
