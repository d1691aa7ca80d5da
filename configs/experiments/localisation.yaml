# Table V: free-text localisation per task (Table V wording, held-out phrasing set 9) on the learned lseg-tiny map with the map's own rooms; no oracle (the floor-plan-rooms oracle: LOVMM_MAP_ROOMS=floor-plan; embedder quality: add --quality-out FILE); a later --out FILE replaces the published path.
study: localisation          # lovmm.eval.studies.localisation
title: "Table V: localisation per task, lseg-tiny, map rooms"
args: [--seeds, 2, --threads, 1, --embedders, lseg-tiny, --phrasings, table_v, held_out_9,
       --out, benchmarks/results/localisation_lseg_tiny_map_rooms.json]
tiny_args: [--text-only, --tasks, A, --seeds, 1, --embedders, semantic, --phrasings, table_v, held_out_9]
