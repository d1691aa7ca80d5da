# CLIPort at the tiny widths: its config changes only switches (input crop, no bottleneck, 3-DoF).
name: cliport
label: "CLIPort (tiny baseline config)"
configs: [configs/tiny.yaml, configs/baselines/cliport.yaml]
