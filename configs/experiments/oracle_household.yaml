# The oracle ceiling of Tables I/II: OVMM tasks A-P, 20 seeds, through the agent with oracle manipulation (the simulator's expert) and everything else its own (robot view, lseg-tiny map, map rooms, the parser); its --out is a path without suffix (.json and .md are written).
study: oracle_household      # lovmm.eval.studies.oracle_household
title: "OVMM A-P with oracle manipulation, 20 seeds"
args: [--tasks, all, --seeds, 20, --workers, 1, --out, benchmarks/results/oracle_household_20seeds_lseg_tiny]
tiny_args: [--tasks, M, --seeds, 1, --embedder, semantic]
