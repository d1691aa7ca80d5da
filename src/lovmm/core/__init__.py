"""The lowest layer of lovmm: types and helpers every other package may use.

``observation`` (``Observation``, ``Step``), ``step`` (``StepResult``: a primitive's outcome),
``grid`` (``GridMap``: the 2-D map format the simulator's ground truth, the map builder and the
planners share), ``atomic`` (atomic file writes) and ``stdio`` (silencing C-level output). Nothing
here imports another lovmm package but ``lovmm.errors``.
"""
