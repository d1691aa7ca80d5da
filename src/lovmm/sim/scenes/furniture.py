"""Procedural furniture built from boxes and cylinders (no external assets).

Every piece is placed by ``origin`` (the xy centre of its footprint on the floor) and ``yaw``;
in its own frame the front faces -y (where the robot stands) and the back is at +y. Pieces
that carry a workspace return the workspace they registered.
"""

from __future__ import annotations

import math

from lovmm import geometry
from lovmm.sim.scenes.base import SceneBuilder, SceneWorkspace

Rgba = tuple[float, float, float, float]

WOOD: Rgba = (0.55, 0.38, 0.22, 1.0)
LIGHT_WOOD: Rgba = (0.76, 0.6, 0.42, 1.0)
WHITE: Rgba = (0.93, 0.93, 0.93, 1.0)
GREY: Rgba = (0.5, 0.5, 0.52, 1.0)
DARK: Rgba = (0.2, 0.2, 0.22, 1.0)

REGION_X, REGION_Y = 1.0, 0.5
# The observed region's near long edge lies this far inside the front edge of the furniture that
# carries it, on every piece; the canonical standing pose (the calibrated view on the region) thus
# puts the base centre ``geometry.VIEW_NEAR - REGION_INSET`` = 0.52 m from that front edge.
REGION_INSET = geometry.REGION_INSET


def _front_region_center(origin: tuple[float, float], yaw: float, local_y: float) -> tuple[float, float]:
    c, s = math.cos(yaw), math.sin(yaw)
    return origin[0] - s * local_y, origin[1] + c * local_y


def sofa(
    b: SceneBuilder,
    category: str,
    origin: tuple[float, float],
    yaw: float,
    rgba: Rgba,
    workspace: str | None = None,
    room: str = "",
    style: str = "flat",
) -> SceneWorkspace | None:
    """A three-seat sofa (1.5 x 0.9 m, seat at 0.42 m); the seat carries the workspace."""
    seat_z, depth = 0.42, 0.62
    ids = [b.local_box(category, origin, yaw, (0, -0.14, 0.15), (0.75, 0.31, 0.15), rgba)]
    if style == "flat":
        ids.append(b.local_box(category, origin, yaw, (0, -0.14, 0.36), (0.65, 0.31, 0.06), rgba))
    else:
        ids += b.surface_patch(category, _front_region_center(origin, yaw, -0.14), (1.3, depth), seat_z, yaw,
                               style, rgba, thickness=0.12, obstacle=True)
    ids.append(b.local_box(category, origin, yaw, (0, 0.32, 0.45), (0.75, 0.13, 0.45), rgba))  # backrest
    for sx in (-1, 1):  # armrests
        ids.append(b.local_box(category, origin, yaw, (sx * 0.7, -0.14, 0.31), (0.05, 0.31, 0.31), rgba))
    if workspace is None:
        return None
    front = -0.45  # the seat base's front edge
    return b.workspace(workspace, category, room, _front_region_center(origin, yaw, front + REGION_INSET + REGION_Y / 2),
                       seat_z, yaw, style, tuple(ids))


def armchair(
    b: SceneBuilder, category: str, origin: tuple[float, float], yaw: float, rgba: Rgba,
    workspace: str | None = None, room: str = "", style: str = "flat",
) -> SceneWorkspace | None:
    """A wide lounge chair (1.25 x 0.85 m, seat at 0.45 m) whose seat carries a workspace."""
    seat_z = 0.45
    ids = [b.local_box(category, origin, yaw, (0, -0.1, seat_z / 2), (0.62, 0.32, seat_z / 2), rgba)]
    ids.append(b.local_box(category, origin, yaw, (0, 0.32, 0.5), (0.62, 0.1, 0.5), rgba))
    for sx in (-1, 1):
        ids.append(b.local_box(category, origin, yaw, (sx * 0.59, -0.1, 0.33), (0.03, 0.32, 0.33), rgba))
    if workspace is None:
        return None
    front = -0.42  # the seat's front edge
    return b.workspace(workspace, category, room, _front_region_center(origin, yaw, front + REGION_INSET + REGION_Y / 2),
                       seat_z, yaw, style, tuple(ids))


def bed(
    b: SceneBuilder, category: str, origin: tuple[float, float], yaw: float, rgba: Rgba,
    workspace: str | None = None, room: str = "", style: str = "flat", size: tuple[float, float] = (1.9, 1.2),
    clutter: bool = False,
) -> SceneWorkspace | None:
    """A bed (long side to the front, headboard along the back); the mattress front carries a workspace."""
    w, d = size
    top = 0.52
    ids = [b.local_box(category, origin, yaw, (0, 0, 0.15), (w / 2, d / 2, 0.15), WOOD)]
    if style == "flat":
        ids.append(b.local_box(category, origin, yaw, (0, 0, (0.3 + top) / 2), (w / 2 - 0.02, d / 2 - 0.02,
                                                                                (top - 0.3) / 2), rgba))
    else:
        ids += b.surface_patch(category, _front_region_center(origin, yaw, 0.0), (w - 0.04, d - 0.04), top, yaw,
                               style, rgba, thickness=top - 0.3, obstacle=True)
    ids.append(b.local_box(category, origin, yaw, (0, d / 2 + 0.04, 0.5), (w / 2, 0.04, 0.5), WOOD))  # headboard
    if clutter:  # pillows at the back, outside the observed region
        for sx in (-0.45, 0.45):
            ids.append(b.local_box("pillow", origin, yaw, (sx, d / 2 - 0.2, top + 0.06), (0.3, 0.15, 0.06), WHITE))
    if workspace is None:
        return None
    ylocal = -d / 2 + REGION_INSET + REGION_Y / 2
    return b.workspace(workspace, category, room, _front_region_center(origin, yaw, ylocal), top, yaw, style,
                       tuple(ids))


def table(
    b: SceneBuilder, category: str, origin: tuple[float, float], yaw: float, rgba: Rgba,
    workspace: str | None = None, room: str = "", style: str = "flat", size: tuple[float, float] = (1.3, 0.7),
    height: float = 0.72, clutter: bool = False,
) -> SceneWorkspace | None:
    """A table or desk: top slab on four legs; the front of the top carries a workspace."""
    w, d = size
    t = 0.04
    ids = []
    if style == "flat":
        ids.append(b.local_box(category, origin, yaw, (0, 0, height - t / 2), (w / 2, d / 2, t / 2), rgba))
    else:
        ids += b.surface_patch(category, _front_region_center(origin, yaw, 0.0), (w, d), height, yaw, style, rgba,
                               thickness=t, obstacle=True)
    for sx in (-1, 1):
        for sy in (-1, 1):
            ids.append(b.local_box(category, origin, yaw, (sx * (w / 2 - 0.04), sy * (d / 2 - 0.04),
                                                           (height - t) / 2), (0.025, 0.025, (height - t) / 2), WOOD))
    if clutter:  # a lamp and books at the back corners, outside the observed region
        ids.append(b.local_box("books", origin, yaw, (-(w / 2 - 0.1), d / 2 - 0.07, height + 0.05),
                               (0.08, 0.05, 0.05), (0.7, 0.2, 0.2, 1.0)))
        ids.append(b.local_box("lamp", origin, yaw, ((w / 2 - 0.1), d / 2 - 0.07, height + 0.15),
                               (0.05, 0.05, 0.15), (0.95, 0.85, 0.5, 1.0)))
    if workspace is None:
        return None
    ylocal = -d / 2 + REGION_INSET + REGION_Y / 2
    return b.workspace(workspace, category, room, _front_region_center(origin, yaw, ylocal), height, yaw, style,
                       tuple(ids))


def cabinet(
    b: SceneBuilder, category: str, origin: tuple[float, float], yaw: float, size: tuple[float, float, float],
    rgba: Rgba, drawers: int = 0,
) -> list[int]:
    """A closed cabinet (wardrobe, dresser, washing machine, counter), optionally with drawer fronts."""
    w, d, h = size
    ids = [b.local_box(category, origin, yaw, (0, 0, h / 2), (w / 2, d / 2, h / 2), rgba)]
    for i in range(drawers):
        z = (i + 0.5) * h / drawers
        ids.append(b.local_box(category, origin, yaw, (0, -d / 2 - 0.005, z), (w / 2 - 0.04, 0.006, h / drawers / 2 - 0.03),
                               DARK))
    return ids


def floor_area(
    b: SceneBuilder, workspace: str, category: str, room: str, center: tuple[float, float], yaw: float,
    rgba: Rgba, style: str = "flat", size: tuple[float, float] = (1.2, 0.7), texture: str | None = None,
) -> SceneWorkspace:
    """A floor workspace marked by a mat, a patterned carpet (``texture``) or a tiled patch (walkable)."""
    top = 0.012
    ids = b.surface_patch(category, center, size, top, yaw, style, rgba, thickness=top, texture=texture)
    return b.workspace(workspace, category, room, center, top, yaw, style, tuple(ids), texture)


def basket_shelf(
    b: SceneBuilder, category: str, origin: tuple[float, float], yaw: float, rgba: Rgba,
    workspace: str, room: str, style: str = "flat",
) -> SceneWorkspace:
    """A low pantry shelf holding a wide open basket; the basket's floor carries a workspace."""
    shelf_h = 0.35
    w, d = 1.3, 0.75
    ids = [b.local_box("pantry shelf", origin, yaw, (0, 0, shelf_h / 2), (w / 2, d / 2, shelf_h / 2), WOOD)]
    ids.append(b.local_box("pantry shelf", origin, yaw, (0, d / 2 - 0.05, 1.0), (w / 2, 0.05, 1.0), WOOD))
    floor_z = shelf_h + 0.01
    ids += b.surface_patch(category, _front_region_center(origin, yaw, -0.07), (1.12, 0.6), floor_z, yaw, style,
                           rgba, thickness=0.01, obstacle=True)
    wall_h = 0.06
    for sx in (-1, 1):  # rims outside the observed region
        ids.append(b.local_box(category, origin, yaw, (sx * 0.57, -0.07, floor_z + wall_h / 2), (0.01, 0.31, wall_h / 2),
                               rgba))
    for sy in (-1, 1):
        ids.append(b.local_box(category, origin, yaw, (0, -0.07 + sy * 0.31, floor_z + wall_h / 2), (0.57, 0.01, wall_h / 2),
                               rgba))
    front = -0.07 - 0.32  # the basket rim's front edge
    return b.workspace(workspace, category, room, _front_region_center(origin, yaw, front + REGION_INSET + REGION_Y / 2),
                       floor_z, yaw, style, tuple(ids))


def plant(b: SceneBuilder, xy: tuple[float, float], height: float = 0.9) -> list[int]:
    """A potted plant: pot and foliage cylinders."""
    return [
        b.cylinder("plant", (xy[0], xy[1], 0.15), 0.15, 0.3, (0.6, 0.35, 0.25, 1.0)),
        b.cylinder("plant", (xy[0], xy[1], 0.3 + (height - 0.3) / 2), 0.22, height - 0.3, (0.2, 0.55, 0.25, 1.0)),
    ]


def sink(b: SceneBuilder, origin: tuple[float, float], yaw: float) -> list[int]:
    """A bathroom vanity with a basin (a recessed top)."""
    ids = cabinet(b, "sink", origin, yaw, (0.9, 0.5, 0.82), WHITE, drawers=0)
    ids.append(b.local_box("sink", origin, yaw, (0, 0, 0.85), (0.3, 0.18, 0.03), (0.8, 0.85, 0.9, 1.0)))
    ids.append(b.local_box("mirror", origin, yaw, (0, 0.22, 1.5), (0.4, 0.02, 0.35), (0.75, 0.85, 0.95, 1.0)))
    return ids
