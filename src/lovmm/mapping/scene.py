"""What the map builder needs from a scene, and a small test room that provides it.

The builder talks to a scene through ``MapScene``, a narrow interface any scene can provide
(the household scenes in ``lovmm.sim.scenes`` do; so does ``build_test_room`` below):

- ``client``: the PyBullet physics client id the scene is loaded in;
- ``categories``: ``{body_uid: name}`` (or ``{(body_uid, link_index): name}`` for one link of a
  multi-link body) -- the semantic category of everything the camera can see. Workspace
  furniture should carry its workspace phrase ("bedroom sofa"); everything else a plain
  name ("wall", "floor", "lamp"). Bodies not listed are "other";
- ``floor_bounds``: ``[[x0, x1], [y0, y1]]`` world extent of the walkable floor (the map's extent);
- ``floor_ids``: the bodies the robot drives on (excluded from obstacles and collision checks);
- ``workspace_names``: the workspace phrases of the scene (optional, for listings);
- ``rooms``: the floor plan (optional): objects with ``name`` and ``extent`` ``[[x0, x1], [y0, y1]]``
  (or ``(name, extent)`` pairs). They are the scene's annotation, not perceived: the map finds
  its own rooms (``lovmm.mapping.rooms``), and stores the floor plan only when it is built with
  ``rooms="floor-plan"`` (an oracle, labelled so in ``meta["rooms_source"]``) -- and for
  evaluations that score the map's rooms against it.

``as_map_scene`` adapts any object with those attributes (an object with a ``map_scene()``
method may return the interface instead).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pybullet as p

from lovmm.errors import LovmmError


class MapSceneError(LovmmError, ValueError):
    """A scene that does not provide what the map builder needs."""


@dataclass
class MapScene:
    """The part of a scene the map builder and the navigation code use."""

    client: int
    categories: Mapping[Any, str]
    floor_bounds: np.ndarray
    floor_ids: tuple[int, ...] = ()
    workspace_names: tuple[str, ...] = ()
    rooms: tuple[tuple[str, np.ndarray], ...] = ()  # the floor plan (an oracle): (name, [[x0, x1], [y0, y1]])
    extra: dict[str, Any] = field(default_factory=dict)

    def category_names(self) -> list[str]:
        """Sorted distinct category names of the scene."""
        return sorted(set(self.categories.values()))

    def bodies_of(self, name: str) -> list[Any]:
        """Keys of ``categories`` (body uids or (uid, link)) whose category is ``name``."""
        return [k for k, v in self.categories.items() if v == name]


def as_map_scene(scene: Any) -> MapScene:
    """Adapt ``scene`` (a ``MapScene``, or anything with the documented attributes) to ``MapScene``."""
    if isinstance(scene, MapScene):
        return scene
    if hasattr(scene, "map_scene") and callable(scene.map_scene):
        return as_map_scene(scene.map_scene())
    missing = [a for a in ("client", "categories", "floor_bounds") if not hasattr(scene, a)]
    if missing:
        raise MapSceneError(
            f"{type(scene).__name__} lacks {', '.join(missing)}; a mappable scene needs client, "
            "categories ({body: name}), floor_bounds ([[x0, x1], [y0, y1]]) and optionally floor_ids"
        )
    categories = dict(scene.categories)
    floor_ids = tuple(getattr(scene, "floor_ids", ()) or (k for k, v in categories.items() if v == "floor"))
    bounds = np.asarray(scene.floor_bounds, dtype=np.float64)
    if bounds.shape != (2, 2) or not np.all(bounds[:, 1] > bounds[:, 0]):
        raise MapSceneError(f"floor_bounds must be [[x0, x1], [y0, y1]] with x1 > x0 and y1 > y0, got {bounds.tolist()}")
    return MapScene(
        client=int(scene.client),
        categories=categories,
        floor_bounds=bounds,
        floor_ids=tuple(int(f) for f in floor_ids if not isinstance(f, tuple)),
        workspace_names=tuple(getattr(scene, "workspace_names", ()) or ()),
        rooms=_rooms(getattr(scene, "rooms", ()) or ()),
    )


def _rooms(rooms: Any) -> tuple[tuple[str, np.ndarray], ...]:
    out = []
    for r in rooms:
        name, extent = (r.name, r.extent) if hasattr(r, "name") else r
        extent = np.asarray(extent, dtype=np.float64)
        if extent.shape != (2, 2) or not np.all(extent[:, 1] > extent[:, 0]):
            raise MapSceneError(f"room '{name}': its extent must be [[x0, x1], [y0, y1]] with x1 > x0 and y1 > y0, "
                             f"got {extent.tolist()}")
        out.append((str(name), extent))
    return tuple(out)


# --- a small room for tests, benchmarks and `lovmm map build --scene test-room` ------------


def _box(client: int, half: tuple[float, float, float], pos: tuple[float, float, float], rgba: tuple) -> int:
    col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
    vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=rgba, physicsClientId=client)
    return p.createMultiBody(0, col, vis, basePosition=pos, physicsClientId=client)


def build_test_room(client: int | None = None, size: tuple[float, float] = (4.0, 3.0)) -> MapScene:
    """A walled room with a sofa, a table and a low partition between them (for tests).

    The room spans ``[0, size[0]] x [0, size[1]]``; the partition leaves a passage at one end,
    so a robot going from the sofa to the table must drive around it.
    """
    if client is None:
        client = p.connect(p.DIRECT)
    sx, sy = size
    wall_h, wall_t = 1.2, 0.05
    cats: dict[int, str] = {}
    floor = _box(client, (sx / 2 + 0.5, sy / 2 + 0.5, 0.01), (sx / 2, sy / 2, -0.01), (0.75, 0.75, 0.72, 1))
    cats[floor] = "floor"
    walls = [
        ((sx / 2 + wall_t, wall_t, wall_h / 2), (sx / 2, -wall_t, wall_h / 2)),
        ((sx / 2 + wall_t, wall_t, wall_h / 2), (sx / 2, sy + wall_t, wall_h / 2)),
        ((wall_t, sy / 2, wall_h / 2), (-wall_t, sy / 2, wall_h / 2)),
        ((wall_t, sy / 2, wall_h / 2), (sx + wall_t, sy / 2, wall_h / 2)),
    ]
    for half, pos in walls:
        cats[_box(client, half, pos, (0.92, 0.9, 0.85, 1))] = "wall"
    # partition across x = sx/2, from y = 0 to y = 0.6 * sy; the passage is near y = sy
    cats[_box(client, (0.04, 0.3 * sy, 0.5), (sx / 2, 0.3 * sy, 0.5), (0.5, 0.5, 0.55, 1))] = "partition"
    cats[_box(client, (0.25, 0.5, 0.22), (0.35, 0.7, 0.22), (0.55, 0.27, 0.2, 1))] = "sofa"
    cats[_box(client, (0.4, 0.3, 0.37), (sx - 0.8, 0.7, 0.37), (0.3, 0.5, 0.3, 1))] = "table"
    return MapScene(
        client=client,
        categories=cats,
        floor_bounds=np.array([[0.0, sx], [0.0, sy]]),
        floor_ids=(floor,),
        workspace_names=("sofa", "table"),
    )


TEST_SCENES = {"test-room": build_test_room}
"""Scenes owned by the mapping package, resolved before the SCENES registry by ``open_scene``."""


def open_scene(name: str, seed: int = 0) -> MapScene:
    """Load scene ``name`` (``test-room`` or a SCENES plugin) into a new DIRECT client."""
    if name in TEST_SCENES:
        return TEST_SCENES[name]()
    import inspect

    from lovmm.registry import SCENES, RegistryError

    try:
        builder = SCENES.get(name)
    except RegistryError as exc:
        raise MapSceneError(f"{exc}; or the mapping test scene: {', '.join(TEST_SCENES)}") from None
    except ImportError as exc:
        raise MapSceneError(f"the scene registry could not be loaded ({exc}); known here: {', '.join(TEST_SCENES)}") from None
    try:
        takes_seed = "seed" in inspect.signature(builder).parameters
    except (TypeError, ValueError):  # a builder without an introspectable signature
        takes_seed = False
    scene = builder(seed=seed) if takes_seed else builder()
    if not hasattr(scene, "client") and hasattr(scene, "load") and callable(scene.load):
        client = p.connect(p.DIRECT)
        loaded = scene.load(client)
        scene = loaded if loaded is not None else scene
    return as_map_scene(scene)
