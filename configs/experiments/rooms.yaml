# Rooms found on the lseg-tiny map (no paper table; the map rooms Table V's localisation uses) against each scene's floor plan, the ground truth it is scored against (--embedder semantic: the ground-truth-segmentation oracle embedder).
study: rooms                 # lovmm.eval.studies.rooms
title: "Rooms on the map against the floor plan, lseg-tiny"
args: [--out, benchmarks/results/rooms_lseg_tiny.json]
tiny_args: [--scenes, bedroom-a, --embedder, semantic]
