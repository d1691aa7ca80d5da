# The premise of Table III: on the 6-DoF tabletop tasks the full oracle against the best 3-DoF (yaw-only) oracle, both the simulator's expert, 50 test seeds (variants: -- --bins 8 --out benchmarks/results/oracle_binned_8.json; --tilt-errors 0,3,6,10,15, see benchmarks/results/INDEX.md).
study: oracle_3dof           # lovmm.eval.studies.oracle_3dof
title: "6-DoF tasks: full oracle against a 3-DoF oracle, 50 seeds"
args: [--seeds, 50, --out, benchmarks/results/oracle_3dof_50seeds.json]
tiny_args: [--tasks, carpet-bed-put-block-in-bowl-6dof, --seeds, 1]
