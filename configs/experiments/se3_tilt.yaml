# Table III's SE(3) heads: the place tilt error of Table I second-version checkpoints on held-out demos of G and H, at the demo's place pixel and bin (the ground truth, --at demo); needs runs/se3_tilt/demos and the runs/table1_v2 checkpoints (val-split variants: se3_tilt_val_{demo,transport}.json's commands).
study: se3_tilt              # lovmm.eval.studies.se3_tilt
title: "SE(3) heads: place tilt error on the 6-DoF tasks' test demos"
args: [--demos, runs/se3_tilt/demos, --split, test,
       --checkpoint, lovmm-seed0=runs/table1_v2/select/lovmm/seed-0/best.ckpt,
       --checkpoint, lovmm-seed1=runs/table1_v2/select/lovmm/seed-1/best.ckpt,
       --checkpoint, lovmm-seed2=runs/table1_v2/select/lovmm/seed-2/best.ckpt,
       --checkpoint, lovmm-se3local-seed0=runs/table1_v2/select/lovmm-se3local/seed-0/best.ckpt,
       --checkpoint, lovmm-se3local-seed1=runs/table1_v2/select/lovmm-se3local/seed-1/best.ckpt,
       --checkpoint, lovmm-se3local-seed2=runs/table1_v2/select/lovmm-se3local/seed-2/best.ckpt,
       --checkpoint, lovmm-se3fine-seed0=runs/table1_v2/select/lovmm-se3fine/seed-0/best.ckpt,
       --checkpoint, lovmm-se3fine-seed1=runs/table1_v2/select/lovmm-se3fine/seed-1/best.ckpt,
       --checkpoint, lovmm-se3fine-seed2=runs/table1_v2/select/lovmm-se3fine/seed-2/best.ckpt,
       --out, benchmarks/results/se3_tilt_table1.json]
