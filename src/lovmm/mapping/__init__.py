"""Vision-language grid maps: building from RGB-D frames, pixel embedders, queries, drawing.

The flow: ``build_map(scene)`` (builder.py) renders frames with ``camera.py``, embeds pixels
with a ``MAP_EMBEDDERS`` plugin (embedders.py) and accumulates a ``GridMap`` (grid.py, saved as
a compact .npz); ``localize(map, phrase)`` (query.py) finds a workspace and a standing pose;
``save_map_png`` (render.py) draws it. ``scene.py`` documents what a scene must provide.
"""

from lovmm.mapping.builder import MapBuilder, MapBuildError, build_map
from lovmm.mapping.grid import GridMap, MapFileError
from lovmm.mapping.query import QueryError, QueryResult, localize
from lovmm.mapping.scene import MapScene, SceneError, as_map_scene, build_test_room, open_scene

__all__ = [
    "GridMap", "MapBuildError", "MapBuilder", "MapFileError", "MapScene", "QueryError", "QueryResult",
    "SceneError", "as_map_scene", "build_map", "build_test_room", "localize", "open_scene",
]
