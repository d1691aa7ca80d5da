# bfloat16 mixed precision for training and act() (on CPU: autocast, fast on AMX-BF16 CPUs).
# `precision: auto` in configs/lovmm.yaml picks this on CPUs with AMX-BF16; merged onto
# configs/tiny.yaml it is the bf16 arm of the precision comparison (configs/methods/lovmm-bf16.yaml
# against configs/methods/lovmm.yaml in a lovmm experiment).
model:
  precision: bf16-mixed
