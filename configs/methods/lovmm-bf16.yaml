# The precision comparison: LOVMM tiny trained and acting in bfloat16.
name: lovmm-bf16
label: "LOVMM (tiny), bf16-mixed"
configs: [configs/tiny.yaml, configs/trainer/bf16_cpu.yaml]
