"""Evaluation: episodes of a policy in the simulator, TSR tables shaped like the paper's, plots, and the paper's experiments.

- ``tasks``: the paper's 16 tasks (letters, OVMM and tabletop names) and the ``--tasks`` sets;
- ``episodes``: policies (checkpoint, oracle, untrained), one tabletop episode -> one result JSON,
  unbuildable seeds' records;
- ``ovmm``: one OVMM episode (the household simulator and agent, imported only there and by quickstart);
- ``runner``: many episodes (or a shard of them), resumable, in a process pool; a fault in an
  episode stops the run naming it;
- ``tables``: Tables I, II, III, IV and VI from any set of result folders;
- ``plots``: the TSR-vs-demonstrations figure (Fig. 5) and affordance figures;
- ``stats``: the seed-and-episode bootstrap and paired differences of every results table;
- ``jobs``: the one job pool (local processes, inline, Ray) with content-keyed resume;
- ``experiment``: ``lovmm experiment CONFIG``, the paper's protocol (demos, fit, selection, test sets, report);
- ``studies``: measurements of one part (localisation, rooms, the oracle, the parser), run as experiment configs;
- ``cli`` / ``quickstart``: the ``lovmm eval`` and ``lovmm quickstart`` verbs.
"""
