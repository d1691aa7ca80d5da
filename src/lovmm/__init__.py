"""lovmm: language-conditioned open-vocabulary mobile manipulation.

The package follows the data: ``lang`` (parse) -> ``mapping`` (vision-language map) ->
``nav`` (plan and drive) -> ``sim`` (observe, the PyBullet world) -> ``models`` (act) ->
``eval`` (episodes, TSR tables). ``registry`` holds one plugin registry per kind.
"""

__version__ = "0.1.0"
