"""Vision-language grid maps: building from RGB-D frames, pixel embedders, queries, drawing.

The flow: ``build_map(scene)`` (builder.py) renders frames with ``camera.py``, embeds pixels
with a ``MAP_EMBEDDERS`` plugin (embedders.py: ``lseg-tiny``, the learned open-vocabulary
embedder of ``lovmm.perception``; ``semantic``, the ground-truth oracle) and accumulates a
``GridMap`` (grid.py, saved as a compact .npz); ``localize(map, phrase)`` (query.py) finds the
region a free-text workspace phrase names -- against the generic household vocabulary of
``vocabulary.py`` -- and a standing pose; ``save_map_png`` / ``save_labels_png`` (render.py) draw
it. ``scene.py`` documents what a scene must provide.

    import pybullet as p
    from lovmm.registry import SCENES
    from lovmm.mapping import build_map, localize, GridMap
    from lovmm.nav import navigate
    from lovmm.sim.drive import BaseController

    layout = SCENES.build("bedroom-a").load(p.connect(p.DIRECT))
    grid = build_map(layout, embedder="lseg-tiny")  # learned embedder (shipped weights), 5 cm cells
    grid.save("bedroom-a.npz"); grid = GridMap.load("bedroom-a.npz")
    q = localize(grid, "the couch in the bedroom", start_xy=(1.0, 1.0))
    q.mask, q.center, q.standing_xy_yaw            # region, its centre, where to stand
    ctl = BaseController(layout.client, (1.0, 1.0, 0.0), ignore=layout.floor_ids)
    navigate(ctl, grid, q.standing_xy_yaw)         # plan with A* and drive, collision-checked

From the shell: ``lovmm map build --scene bedroom-a --out m.npz`` (``--embedder semantic`` for
the oracle, ``--embedder lseg-tiny:FILE`` for other weights) and
``lovmm map show m.npz --query "the couch" --out m.png``. ``build_map``'s own default is the
``semantic`` oracle (tests and the test room); the agent and the CLIs use ``DEFAULT_EMBEDDER``.
"""

from lovmm.core.grid import GridMap, MapFileError
from lovmm.mapping.builder import MapBuilder, MapBuildError, build_map
from lovmm.mapping.query import QueryError, QueryResult, localize
from lovmm.mapping.scene import MapScene, MapSceneError, as_map_scene, build_test_room, open_scene

__all__ = [
    "GridMap", "MapBuildError", "MapBuilder", "MapFileError", "MapScene", "MapSceneError", "QueryError",
    "QueryResult", "as_map_scene", "build_map", "build_test_room", "localize", "open_scene",
]
