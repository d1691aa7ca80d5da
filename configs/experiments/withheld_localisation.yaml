# Open vocabulary (Table V's language side, no paper table of its own): lseg-tiny-withheld on phrases naming only its 8 withheld categories, against lseg-tiny trained on them; no oracle in the agent, the withheld cells scored against segmentation ground truth.
study: withheld_localisation # lovmm.eval.studies.withheld_localisation
title: "Open vocabulary: localisation of withheld categories"
args: [--seeds, 2, --quality-seeds, 2, --out, benchmarks/results/withheld_localisation_v2.json]
tiny_args: [--seeds, 1, --table-v-tasks, --embedders, lseg-tiny-withheld]
