# Every visible GPU through Lightning's DDP strategy (no home-made launcher).
trainer:
  accelerator: gpu
  devices: -1
  strategy: ddp
