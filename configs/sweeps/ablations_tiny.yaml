# Table III at CPU size: the tiny config and its four one-change ablations, trained on 10 demos
# of two seen tabletop tasks (block-reduced to the tiny config's 64 x 32 automatically) for a
# fixed wall-clock share each, evaluated on 20 test episodes per task. About 1.5 h on 2 cores.
#   lovmm sweep --config configs/sweeps/ablations_tiny.yaml
name: ablations_tiny
out: runs/sweeps/ablations_tiny

demos:
  root: runs/demos
  tasks: [carpet-bed-put-block-in-bowl, sofa-pack-boxes]
  train: 10
  val: 2

fit:
  configs: [configs/tiny.yaml, configs/data/demos_two_tasks.yaml]
  args: [--trainer.max_steps=100000, --trainer.max_time=00:00:12:00, --trainer.val_check_interval=100,
         --trainer.limit_val_batches=8, --checkpoint.every_n_train_steps=100]

eval:
  tasks: carpet-bed-put-block-in-bowl,sofa-pack-boxes
  episodes: 20
  split: test
  select_episodes: 0          # the best-val-loss and the last checkpoint; 0 = the newest of them
  workers: 1

runs:
  - {name: original, method: lovmm}
  - {name: no_aug, method: no_aug, configs: [configs/ablations/no_aug.yaml]}
  - {name: input_crop, method: input_crop, configs: [configs/ablations/input_crop.yaml]}
  - {name: no_bottleneck, method: no_bottleneck, configs: [configs/ablations/no_bottleneck.yaml]}
  - {name: 3dof, method: 3dof, configs: [configs/ablations/3dof.yaml]}
