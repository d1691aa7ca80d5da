# The n = 1, 10, 100 grid of the paper (Tables I and IV, Fig. 5): LOVMM and the two baselines,
# each trained multi-task on n demonstrations per seen task, evaluated on the tabletop versions
# of the unseen tasks (Table IV) and, for Table I, on the seen OVMM tasks (add a second sweep
# or rerun `lovmm eval` on each run's chosen checkpoint with --tasks seen).
#
#   lovmm sweep --config configs/sweeps/demos_grid.yaml
#   lovmm sweep --config configs/sweeps/demos_grid.yaml -- --trainer.devices=4 --trainer.strategy=ddp
#
# `grid: {n: [...]}` repeats every run for each n; run folders are <name>-n<N>.
name: demos_grid
out: runs/sweeps/demos_grid

demos:
  root: runs/demos
  tasks: [sofa-pack-boxes, sofa-pack-google-group, sofa-chair-pack-google-seq, sofa-chair-assemble-kits,
          carpet-bed-pack-shapes, carpet-bed-put-block-in-bowl, carpet-bed-pack-shapes-6dof,
          carpet-bed-put-block-in-bowl-6dof]
  val: 10

grid:
  n: [1, 10, 100]

fit:
  configs: [configs/lovmm.yaml]
  args: [--trainer.max_steps=600000, --checkpoint.save_top_k=-1, --checkpoint.every_n_train_steps=50000]

eval:
  tasks: tabletop            # Table IV: tabletop versions of the unseen tasks I-P
  episodes: 100
  split: test
  select_tasks: tabletop-seen
  select_episodes: 10
  workers: 1

plot: true                   # <out>/fig5_tsr_vs_demos.png

runs:
  - {name: lovmm, method: lovmm}
  - {name: cliport, method: cliport, configs: [configs/baselines/cliport.yaml]}
  - {name: transporter6dof, method: transporter6dof, configs: [configs/baselines/transporter6dof.yaml]}
