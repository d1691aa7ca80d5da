# The precision comparison: CLIPort tiny in bfloat16.
name: cliport-bf16
label: "CLIPort (tiny baseline config), bf16-mixed"
configs: [configs/tiny.yaml, configs/baselines/cliport.yaml, configs/trainer/bf16_cpu.yaml]
