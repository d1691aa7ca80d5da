# The paper's ablation study (Table III): LOVMM and four one-change ablations, each trained from
# scratch on the same 100 demonstrations per seen task and evaluated on the seen OVMM tasks.
#
#   lovmm sweep --config configs/sweeps/ablations.yaml                     # one GPU or CPU
#   lovmm sweep --config configs/sweeps/ablations.yaml -- --trainer.devices=4 --trainer.strategy=ddp
#
# Resumable: a run with done.json is skipped, a half-finished fit resumes from its last.ckpt,
# and evaluation resumes episode by episode. Output: <out>/<run>/{fit.log,train/,select/,eval/,done.json}
# and <out>/tables/table3_ablations.{md,csv}.
name: ablations
out: runs/sweeps/ablations

demos:                       # generated once with `lovmm demos`, shared by every run
  root: runs/demos
  tasks: [sofa-pack-boxes, sofa-pack-google-group, sofa-chair-pack-google-seq, sofa-chair-assemble-kits,
          carpet-bed-pack-shapes, carpet-bed-put-block-in-bowl, carpet-bed-pack-shapes-6dof,
          carpet-bed-put-block-in-bowl-6dof]
  train: 100                 # demonstrations per task (n)
  val: 10                    # validation demonstrations per task (validation loss)

fit:
  configs: [configs/lovmm.yaml]            # the paper-scale model; every run stacks its own configs on top
  # LightningCLI arguments for every run; a checkpoint every 50K steps for the selection on val episodes
  args: [--trainer.max_steps=600000, --checkpoint.save_top_k=-1, --checkpoint.every_n_train_steps=50000]
  # data_args: templates filled with {root} {tasks} {n} {val}; the default fits DemoDataModule:
  # [--data.root={root}, --data.tasks={tasks}, --data.n_demos={n}, --data.n_val_demos={val}]

eval:
  tasks: seen                # Table III: the seen OVMM tasks A-H
  episodes: 100              # test episodes per task
  split: test
  select_tasks: seen         # checkpoint selection on validation episodes of the seen tasks, as the paper
  select_episodes: 10        # 0 = take the last checkpoint
  workers: 1
  nav: map

runs:
  - {name: original, method: lovmm}
  - {name: no_aug, method: no_aug, configs: [configs/ablations/no_aug.yaml]}
  - {name: input_crop, method: input_crop, configs: [configs/ablations/input_crop.yaml]}
  - {name: no_bottleneck, method: no_bottleneck, configs: [configs/ablations/no_bottleneck.yaml]}
  - {name: 3dof, method: 3dof, configs: [configs/ablations/3dof.yaml]}
