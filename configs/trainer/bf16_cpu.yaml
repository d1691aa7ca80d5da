# bfloat16 mixed precision for training and act() (on CPU: autocast, fast on AMX-BF16 CPUs).
# `precision: auto` in configs/lovmm.yaml picks this on CPUs with AMX-BF16; merged onto
# configs/tiny.yaml it is the bf16 arm of the precision comparison (benchmarks/table1.py
# --methods lovmm,lovmm-bf16).
model:
  precision: bf16-mixed
