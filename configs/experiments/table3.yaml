# Table III: LOVMM against its four one-change ablations (without augmentation, input crop, no extra
# bottleneck, 3-DoF), n = 100 household demos per seen task, 2 training seeds each, tested on the
# household seen tasks A-H with map navigation and the robot's own view. Register a run before it
# starts (benchmarks/results/), as for Table I.
#   lovmm experiment configs/experiments/table3.yaml --dry-run
name: table3
title: "Table III: LOVMM and its ablations"
out: runs/experiments/table3

demos: {tasks: ABCDEFGH, train: 100, val: 2}
unseen: ""
fit: {budget_minutes: 10, wall_cap: 6, ckpt_every: 1000, expected_steps: 2500, batch_size: 8}
select: {episodes: 10}

methods:
  lovmm: {seeds: [0, 1]}
  lovmm-no-aug: {seeds: [0, 1]}
  lovmm-input-crop: {seeds: [0, 1]}
  lovmm-no-bottleneck: {seeds: [0, 1]}
  lovmm-3dof: {seeds: [0, 1]}
reference: lovmm
untrained: false

test:
  test_last: true
  sets:
    seen: {episodes: 100}

goals:
  - {name: original_above_no_aug, set: seen, a: lovmm, b: lovmm-no-aug, above: 0}
  - {name: original_above_input_crop, set: seen, a: lovmm, b: lovmm-input-crop, above: 0}
  - {name: original_above_no_bottleneck, set: seen, a: lovmm, b: lovmm-no-bottleneck, above: 0}
  - {name: original_above_3dof, set: seen, a: lovmm, b: lovmm-3dof, above: 0}

tiny:
  out: runs/experiments/table3-tiny
  demos: {tasks: F, train: 1, val: 1}
  fit: {budget_minutes: 5, ckpt_every: 1, max_steps: 2, expected_steps: 2, batch_size: 2}
  select: {episodes: 1}
  methods:
    lovmm: {seeds: [0]}
    lovmm-no-aug: {seeds: [0]}
    lovmm-input-crop: {seeds: [0]}
    lovmm-no-bottleneck: {seeds: [0]}
    lovmm-3dof: {seeds: [0]}
  test: {sets: {seen: {episodes: 1}}}
