"""Studies: measurements of one part of the system (localisation, rooms, the oracle, the parser,
the SE(3) heads, the view), each run by ``lovmm experiment configs/experiments/<name>.yaml``
(a config with ``study: <module>`` and the study's ``args``)."""
