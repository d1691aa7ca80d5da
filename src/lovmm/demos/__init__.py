"""Oracle demonstrations on disk, above the agent: ``make`` (the ``lovmm demos`` verb),
``household`` (the paper's D_i: one OVMM episode solved by the oracle with the agent's map
navigation) and ``oracle`` (the OVMM oracle: ground-truth or map navigation). The tabletop
oracle's episodes are ``lovmm.sim.demos``.
"""
