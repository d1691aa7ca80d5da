# Table I with learned models at CPU scale, as registered in
# benchmarks/results/table1_v4_preregistration.md (issue 22): LOVMM (fine se3-local heads), CLIPort
# and Transporter6DoF trained multi-task on n = 10 household demos (D_i: the robot starts at a random
# pose, navigates with the map and records the oracle's steps, the extra step included, with its own
# view) of each seen task A-H, 10 CPU minutes per run, checkpoints every 1000 steps chosen on 10
# validation episodes per task, tested on 50 household episodes per seen task with map navigation,
# the learned lseg-tiny map, map rooms and the robot's own view.
#   lovmm experiment configs/experiments/table1.yaml --dry-run
#   lovmm experiment configs/experiments/table1.yaml --publish
#   lovmm experiment configs/experiments/table1.yaml --set test.sets.unseen.episodes=10 \
#       --set test.sets.tabletop.episodes=10     # then Tables II and IV for the same checkpoints
name: table1
title: Table I with learned models
out: runs/experiments/table1

demos: {tasks: ABCDEFGH, train: 10, val: 2}
unseen: IJKLMNOP
fit: {budget_minutes: 10, wall_cap: 6, ckpt_every: 1000, expected_steps: 2500, batch_size: 8}
select: {episodes: 10}             # validation episodes per seen task (by: val_loss chooses on the loss instead)

methods:
  lovmm-se3fine: {seeds: [0, 1, 2, 3, 4]}
  cliport: {seeds: [0, 1, 2, 3, 4]}
  transporter6dof: {seeds: [0, 1]}
reference: lovmm-se3fine           # every difference is this row minus another, paired by episode
untrained: configs/tiny.yaml

test:
  test_last: true                  # each run's last.ckpt beside its selected checkpoint (rows @last)
  sets:
    seen: {episodes: 50}
    tabletop-seen: {episodes: 10}
    seen-no-extra: {episodes: 50}

goals:
  - {name: lovmm_mean_tsr_at_least_50, set: seen, method: lovmm-se3fine, mean_at_least: 50}
  - {name: lovmm_ci_excludes_0, set: seen, method: lovmm-se3fine, ci_excludes_0: true}
  - {name: above_cliport, set: seen, a: lovmm-se3fine, b: cliport, above: 0}
  - {name: difference_to_cliport_ci_excludes_0, set: seen, a: lovmm-se3fine, b: cliport, difference_ci_excludes_0: true}
  - {name: above_transporter6dof, set: seen, a: lovmm-se3fine, b: transporter6dof, above: 0}
  - {name: household_at_least_80pct_of_tabletop, method: lovmm-se3fine, household_over_tabletop_at_least: 0.8}

# --tiny: every phase at the smallest size (one seed, task F, one step of everything; a test runs it)
tiny:
  out: runs/experiments/table1-tiny
  demos: {tasks: F, train: 1, val: 1}
  unseen: ""
  fit: {budget_minutes: 5, ckpt_every: 1, max_steps: 2, expected_steps: 2, batch_size: 2}
  select: {episodes: 1}
  methods:
    lovmm-se3fine: {seeds: [0]}
    cliport: {seeds: [0]}
    transporter6dof: {seeds: [0]}
  test:
    sets:
      seen: {episodes: 1}
      tabletop-seen: {episodes: 1}
      seen-no-extra: {episodes: 1}
