# One GPU, bf16 mixed precision where the card supports it.
trainer:
  accelerator: gpu
  devices: 1
  precision: bf16-mixed
