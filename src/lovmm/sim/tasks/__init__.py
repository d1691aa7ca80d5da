"""Tabletop manipulation tasks; importing this package registers every task in ``TASKS``.

One task per module; ``base.Task`` documents the API a task implements.
"""

from lovmm.sim.tasks import (  # noqa: F401  (imported for their registrations)
    carpet_bed_pack_shapes,
    carpet_bed_put_block_in_bowl,
    sofa_chair_assemble_kits,
    sofa_chair_pack_google_seq,
    sofa_pack_boxes,
    sofa_pack_google_group,
)
from lovmm.sim.tasks.base import Task, TaskResetError

__all__ = ["Task", "TaskResetError"]

# The unseen tasks (Task-I to Task-P), on the shared container-packing base where they pack.
from lovmm.sim.tasks import (  # noqa: F401  (imported for their registrations)
    basket_pack_shoes,
    basket_table_put_towels,
    bed_table_organize_bottles,
    carpet_corner_stack_cups,
    desk_corner_tidy_food,
    ground_drawer_sort_toys,
)
