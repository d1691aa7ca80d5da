# A short CPU run: a few hundred steps, validation twice.
trainer:
  max_steps: 200
  val_check_interval: 100
  check_val_every_n_epoch: null
  limit_val_batches: 4
