"""Vision-language grid maps: building from RGB-D frames, pixel embedders, queries, drawing.

The flow: ``build_map(scene)`` (builder.py) renders frames with ``camera.py``, embeds pixels
with a ``MAP_EMBEDDERS`` plugin (embedders.py) and accumulates a ``GridMap`` (grid.py, saved as
a compact .npz); ``localize(map, phrase)`` (query.py) finds a workspace and a standing pose;
``save_map_png`` (render.py) draws it. ``scene.py`` documents what a scene must provide.

    import pybullet as p
    from lovmm.registry import SCENES
    from lovmm.mapping import build_map, localize, GridMap
    from lovmm.nav import BaseController, navigate

    layout = SCENES.build("bedroom-a").load(p.connect(p.DIRECT))
    grid = build_map(layout)                       # semantic embedder, 5 cm cells
    grid.save("bedroom-a.npz"); grid = GridMap.load("bedroom-a.npz")
    q = localize(grid, "bedroom sofa", start_xy=(1.0, 1.0))
    q.mask, q.center, q.standing_xy_yaw            # region, its centre, where to stand
    ctl = BaseController(layout.client, (1.0, 1.0, 0.0), ignore=layout.floor_ids)
    navigate(ctl, grid, q.standing_xy_yaw)         # plan with A* and drive, collision-checked

From the shell: ``lovmm map build --scene bedroom-a --out m.npz`` and
``lovmm map show m.npz --query "bedroom sofa" --out m.png``.
"""

from lovmm.mapping.builder import MapBuilder, MapBuildError, build_map
from lovmm.mapping.grid import GridMap, MapFileError
from lovmm.mapping.query import QueryError, QueryResult, localize
from lovmm.mapping.scene import MapScene, SceneError, as_map_scene, build_test_room, open_scene

__all__ = [
    "GridMap", "MapBuildError", "MapBuilder", "MapFileError", "MapScene", "QueryError", "QueryResult",
    "SceneError", "as_map_scene", "build_map", "build_test_room", "localize", "open_scene",
]
