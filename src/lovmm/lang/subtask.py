"""What a parser returns (ordered :class:`Subtask` s) and how it says it could not.

The paper's parsing step (section 3.1) maps an instruction L to (l_w, l_m) pairs: the target
workspace phrase and the target manipulation phrase. A cross-workspace instruction visits two
workspaces ("pack the mug on the bedroom sofa into the brown box on the bedroom chair"), so it
becomes two subtasks that share the manipulation phrase: the robot picks at the first and
places at the second.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass
from typing import Any

from lovmm.errors import LovmmError

ROLES = ("pick", "place", "pick-place")


class ParserError(LovmmError):
    """Anything that stops a parser from producing subtasks (one line, no secrets)."""


class InstructionError(ParserError, ValueError):
    """The instruction itself cannot be parsed; the message says what was missing."""


class ParserConfigError(ParserError):
    """The parser is not usable as configured (no endpoint, bad option)."""


class ParserServiceError(ParserError):
    """A parser's backing service (an LLM endpoint) failed or answered nonsense."""


@dataclass(frozen=True)
class Subtask:
    """One navigation + manipulation step: go to ``workspace``, do ``manipulation`` there."""

    workspace: str
    manipulation: str
    role: str = "pick-place"
    verb: str = ""
    objects: str = ""
    target: str = ""

    def __post_init__(self) -> None:
        if not self.workspace.strip():
            raise ValueError("a subtask needs a non-empty workspace")
        if not self.manipulation.strip():
            raise ValueError("a subtask needs a non-empty manipulation phrase")
        if self.role not in ROLES:
            raise ValueError(f"subtask role '{self.role}' is not one of {', '.join(ROLES)}")

    def to_dict(self, details: bool = False) -> dict[str, Any]:
        """``{"workspace", "manipulation"}``; with ``details`` also role, verb, objects, target."""
        if details:
            return asdict(self)
        return {"workspace": self.workspace, "manipulation": self.manipulation}


def assign_roles(workspaces: list[str], manipulation: str, **fields: str) -> list[Subtask]:
    """Subtasks for the workspaces visited in order: pick at the first, place at the last."""
    if len(workspaces) == 1:
        return [Subtask(workspaces[0], manipulation, "pick-place", **fields)]
    roles = ["pick"] * (len(workspaces) - 1) + ["place"]
    return [Subtask(w, manipulation, r, **fields) for w, r in zip(workspaces, roles)]


class InstructionParser(ABC):
    """Turns a free-form instruction into the ordered subtasks it asks for."""

    @abstractmethod
    def parse(self, instruction: str) -> list[Subtask]:
        """The subtasks of ``instruction`` in the order the robot visits their workspaces.

        Raises :class:`InstructionError` for input it cannot parse.
        """

    def __call__(self, instruction: str) -> list[Subtask]:
        return self.parse(instruction)
