"""The paper's experiments as library code: ``lovmm experiment configs/experiments/<name>.yaml``.

- :mod:`.config`: experiment and method configs (``configs/experiments``, ``configs/methods``);
- :mod:`.protocol`: demos -> fit -> checkpoint selection -> test sets, as jobs for :mod:`lovmm.eval.jobs`;
- :mod:`.report`: the report (seed-and-episode bootstrap from :mod:`lovmm.eval.stats`, paired
  differences, the selection, the config's goals);
- :mod:`.cli`: the ``lovmm experiment`` verb.
"""
