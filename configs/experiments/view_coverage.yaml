# Tables I/II's navigation premise: the share of each workspace inside the robot's view from the map query's standing pose, aimed and best cell, lseg-tiny map; the workspace's region (ground truth) is the reference.
study: view_coverage         # lovmm.eval.studies.view_coverage
title: "View coverage from the map's standing poses"
args: [--queries, --out, benchmarks/results/view_coverage_queries_lseg_tiny.json]
tiny_args: [--queries, --scenes, bedroom-a, --embedder, semantic]
