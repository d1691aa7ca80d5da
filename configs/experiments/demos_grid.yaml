# Table I's three columns and Fig. 5: every method trained on n = 1, 10 and 100 household demos per
# seen task A-H (one run per method, seed and n), tested on the household seen tasks with map
# navigation and the robot's own view; the report has one row per method and n, and
# fig5_tsr_vs_demos.png plots TSR against n with the seeds' intervals. Register before running.
#   lovmm experiment configs/experiments/demos_grid.yaml --dry-run
name: demos_grid
title: Table I at n = 1, 10 and 100 (Fig. 5)
out: runs/experiments/demos_grid

demos: {tasks: ABCDEFGH, train: [1, 10, 100], val: 2}
unseen: IJKLMNOP
fit: {budget_minutes: 10, wall_cap: 6, ckpt_every: 1000, expected_steps: 2500, batch_size: 8}
select: {episodes: 10}

methods:
  lovmm-se3fine: {seeds: [0, 1, 2]}
  cliport: {seeds: [0, 1, 2]}
  transporter6dof: {seeds: [0, 1]}
reference: lovmm-se3fine
untrained: configs/tiny.yaml

test:
  test_last: true
  sets:
    seen: {episodes: 50}

goals:
  - {name: lovmm_above_cliport, set: seen, a: lovmm-se3fine@n100, b: cliport@n100, above: 0}

tiny:
  out: runs/experiments/demos_grid-tiny
  demos: {tasks: F, train: [1, 2], val: 1}
  unseen: ""
  fit: {budget_minutes: 5, ckpt_every: 1, max_steps: 2, expected_steps: 2, batch_size: 2}
  select: {episodes: 1}
  methods:
    lovmm-se3fine: {seeds: [0]}
    cliport: {seeds: [0]}
    transporter6dof: null
  test: {sets: {seen: {episodes: 1}}}
