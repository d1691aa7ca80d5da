# Registered in benchmarks/results/paper_grid_preregistration.md (issue 25) before its runs; not
# changed after. The paper's whole evaluation in one experiment: Table I at n = 1, 10 and 100 (at
# n = 10 the methods Table I v4 trained are borrowed from it: its runs, selections and test episodes,
# under the same protocol, which `borrow` checks; the paper's heads are trained here at n = 10 too),
# and, with the n = 100 models, Table II (unseen I-P), Table IV (their tabletop versions), Table VI
# (fixed routes against the map) and Table III (the four ablations, trained at n = 100 only).
#   lovmm experiment configs/experiments/paper_grid.yaml --dry-run
name: paper_grid
title: "The paper's evaluation: Table I at n = 1, 10 and 100; Tables II, III, IV and VI with the n = 100 models"
out: runs/experiments/paper_grid

demos: {tasks: ABCDEFGH, train: [1, 10, 100], val: 2}
unseen: IJKLMNOP
fit: {budget_minutes: 10, wall_cap: 6, ckpt_every: 1000, expected_steps: 2500, batch_size: 8}
select: {episodes: 10}

methods:
  lovmm-se3fine: {seeds: [0, 1, 2]}              # LOVMM: Table I v4's variant
  lovmm: {seeds: [0, 1, 2]}                      # the paper's heads beside it; Table III's original
  cliport: {seeds: [0, 1, 2]}
  transporter6dof: {seeds: [0, 1]}
  lovmm-no-aug: {seeds: [0, 1], n: [100]}        # Table III's four one-change ablations of `lovmm`
  lovmm-input-crop: {seeds: [0, 1], n: [100]}
  lovmm-no-bottleneck: {seeds: [0, 1], n: [100]}
  lovmm-3dof: {seeds: [0, 1], n: [100]}
reference: lovmm-se3fine
variants: [lovmm]
# Table I v4's n = 10 runs (5 seeds of LOVMM fine and CLIPort, 2 of Transporter6DoF) are this grid's n = 10
# rows of those methods; run from a frozen worktree, give --out /work/main/runs/experiments/paper_grid and
# the borrowed folder is looked up beside it (runs/experiments/table1 under the same root)
borrow:
  - {experiment: configs/experiments/table1.yaml, n: [10], sets: {seen: seen}}
untrained: configs/tiny.yaml

# Table I's methods on Tables II, IV and VI (the ablations are Table III's, on the seen tasks only);
# each run's last.ckpt is scored on validation beside the chosen checkpoint (the selection table), not
# tested: that would double the seen set's 21,200 test episodes (Table I v4 tested it at n = 10)
test:
  test_last: false
  sets:
    seen: {episodes: 50, episodes_by_n: {100: 100}}
    unseen: {episodes: 50, n: [100], methods: &table1 [lovmm-se3fine, lovmm, cliport, transporter6dof]}
    tabletop: {episodes: 50, n: [100], methods: *table1}
    unseen-fnr: {episodes: 50, n: [100], methods: *table1}

goals:
  - {name: lovmm_n1_at_least_paper_53.4, set: seen, method: lovmm-se3fine@n1, mean_at_least: 53.4}
  - {name: lovmm_n100_at_least_paper_60.7, set: seen, method: lovmm-se3fine@n100, mean_at_least: 60.7}
  - {name: lovmm_n1_above_cliport_ci, set: seen, a: lovmm-se3fine@n1, b: cliport@n1, difference_ci_excludes_0: true}
  - {name: lovmm_n10_at_least_paper_49.8, set: seen, method: lovmm-se3fine@n10, mean_at_least: 49.8}
  - {name: lovmm_n10_above_cliport_ci, set: seen, a: lovmm-se3fine@n10, b: cliport@n10, difference_ci_excludes_0: true}
  - {name: lovmm_n100_above_cliport_ci, set: seen, a: lovmm-se3fine@n100, b: cliport@n100, difference_ci_excludes_0: true}
  - {name: table2_at_least_20, set: unseen, method: lovmm-se3fine@n100, mean_at_least: 20}
  - {name: table2_above_cliport_ci, set: unseen, a: lovmm-se3fine@n100, b: cliport@n100, difference_ci_excludes_0: true}
  - {name: table3_no_aug_below_original_ci, set: seen, a: lovmm@n100, b: lovmm-no-aug@n100, difference_ci_excludes_0: true}
  - {name: table3_input_crop_below_original_ci, set: seen, a: lovmm@n100, b: lovmm-input-crop@n100, difference_ci_excludes_0: true}
  - {name: table3_no_bottleneck_below_original_ci, set: seen, a: lovmm@n100, b: lovmm-no-bottleneck@n100, difference_ci_excludes_0: true}
  - {name: table3_3dof_below_original_ci, set: seen, a: lovmm@n100, b: lovmm-3dof@n100, difference_ci_excludes_0: true}
# Read from the report rather than a goal line: every seen task at n = 100 against the paper's cell,
# Table VI per task (LOVMM with the map at or above each FNR row), G, H, O, P under both success
# checks (its 6-DoF table), and the grid's wall time per phase (its "seconds").

tiny:
  out: runs/experiments/paper_grid-tiny
  demos: {tasks: F, train: [1, 2], val: 1}
  borrow: []
  unseen: N
  fit: {budget_minutes: 5, ckpt_every: 1, max_steps: 2, expected_steps: 2, batch_size: 2}
  select: {episodes: 1}
  methods:
    lovmm-se3fine: {seeds: [0]}
    lovmm: {seeds: [0]}
    cliport: {seeds: [0]}
    transporter6dof: null
    lovmm-no-aug: {seeds: [0], n: [2]}
    lovmm-input-crop: null
    lovmm-no-bottleneck: null
    lovmm-3dof: {seeds: [0], n: [2]}
  test:
    sets:
      seen: {episodes: 1, episodes_by_n: null}   # (the merge would keep {100: 100})
      unseen: {episodes: 1, n: [2]}
      tabletop: {episodes: 1, n: [2]}
      unseen-fnr: {episodes: 1, n: [2]}
