"""The household benchmark's workspace names and the scenes they are in (SPEC.md section 4).

This is benchmark data, not language: the scenes register their workspaces under these names and
the evaluation compares against them. The instruction parsers never read it (a place phrase stays
what the instruction says, and the map decides which region it means); ``tests/lang`` checks
that the parsers run with this module blocked. It belongs with the scenes
(``lovmm.sim.scenes.vocabulary``) and lives here only until its callers import it from there.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class WorkspaceName:
    """One named workspace of the household scenes: its name, room and furniture."""

    name: str
    room: str
    furniture: str
    scenes: tuple[str, ...]


# The workspaces of the household scenes (SPEC.md section 4, paper appendix), with the names
# the scenes are registered under in lovmm.sim.scenes.
WORKSPACES: tuple[WorkspaceName, ...] = (
    WorkspaceName("bedroom sofa", "bedroom", "sofa", ("bedroom-a",)),
    WorkspaceName("bedroom chair", "bedroom", "chair", ("bedroom-a",)),
    WorkspaceName("living room carpet", "living room", "carpet", ("living-room-a", "living-room-b")),
    WorkspaceName("balcony bed", "balcony", "bed", ("living-room-a",)),
    WorkspaceName("guest room bed", "guest room", "bed", ("guest-room",)),
    WorkspaceName("guest room table", "guest room", "table", ("guest-room",)),
    WorkspaceName("laundry room floor", "laundry room", "floor", ("laundry-bathroom",)),
    WorkspaceName("bathroom sink", "bathroom", "sink", ("laundry-bathroom",)),
    WorkspaceName("office room desk", "office room", "desk", ("office-room",)),
    WorkspaceName("office room corner", "office room", "corner", ("office-room",)),
    WorkspaceName("living room corner", "living room", "corner", ("living-room-b",)),
    WorkspaceName("bedroom floor", "bedroom", "floor", ("bedroom-b",)),
    WorkspaceName("drawer dresser", "bedroom", "drawer dresser", ("bedroom-b",)),
    WorkspaceName("kitchen pantry basket", "kitchen", "pantry basket", ("kitchen-living-room-c",)),
    WorkspaceName("living room table", "living room", "table", ("kitchen-living-room-c",)),
)

WORKSPACE_NAMES: tuple[str, ...] = tuple(dict.fromkeys(w.name for w in WORKSPACES))

# Scene key -> its workspace names, in the order the SPEC table lists them.
SCENE_WORKSPACES: dict[str, tuple[str, ...]] = {}
for _w in WORKSPACES:
    for _s in _w.scenes:
        SCENE_WORKSPACES[_s] = tuple(dict.fromkeys((*SCENE_WORKSPACES.get(_s, ()), _w.name)))
