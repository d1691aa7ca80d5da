"""Tabletop manipulation tasks; importing this package registers every task in ``TASKS``.

One task per module; ``base.Task`` documents the API a task implements.
"""

from lovmm.sim.tasks import (  # noqa: F401  (imported for their registrations)
    carpet_bed_put_block_in_bowl,
    sofa_pack_boxes,
)
from lovmm.sim.tasks.base import Task, TaskResetError

__all__ = ["Task", "TaskResetError"]
