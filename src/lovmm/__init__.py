"""lovmm: language-conditioned open-vocabulary mobile manipulation.

The package follows the data: ``lang`` (parse) -> ``mapping`` (vision-language map) ->
``nav`` (plan and drive) -> ``sim`` (observe, the PyBullet world) -> ``models`` (act) ->
``eval`` (episodes, TSR tables). ``registry`` holds one plugin registry per kind.

Imports run one way, lowest layer first: ``core`` -> ``lang`` -> ``sim`` -> ``data`` -> ``models``
-> ``mapping`` -> ``perception`` | ``nav`` -> ``agent`` -> ``demos`` -> ``eval`` -> the CLI verbs (the
import-linter contract in ``pyproject.toml``, checked by ``tests/test_layers.py``).
"""

__version__ = "0.1.0"
