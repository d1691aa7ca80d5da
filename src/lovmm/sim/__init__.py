"""The PyBullet simulator: world, mobile suction robot, objects, tasks, env and demonstrations.

- ``world``: ``World`` (a deterministic DIRECT client, ``SimObject`` table, orthographic
  heightmap rendering: ``render_view`` is the robot's own view, ``render_workspace`` a
  workspace's ground-truth frame; ``render_scene`` for debugging);
- ``workspace``: ``Workspace`` frames that tasks build on;
- ``robot``: ``MobileSuctionRobot`` (generated URDF, kinematic arm, suction, the
  pick and place primitives) and ``suction_contact``;
- ``objects``: generators (blocks, boxes, bowls, shapes, kit boards, generic cuboid/cylinder/
  open-container/round-container/prism builders) and the named-mesh set, with seen/unseen splits;
- ``tasks``: the ``Task`` base class (API in ``tasks/base.py``) and one module per task;
- ``scenes``: the household scenes (rooms, furniture, textures and the workspaces, each
  defined once with its canonical standing pose);
- ``env``: ``TabletopEnv`` (a task's household workspace(s), the robot at the canonical standing
  poses) and ``StepResult``; ``household_env``: ``OvmmEnv`` (navigation, the robot's own view);
  ``household_oracle`` / ``household_demos``: the OVMM oracle and its demonstrations (D_i);
  ``demos``: ``generate_episode``, ``split_seed`` and ``lovmm demos`` (tabletop and household);
  ``poses``: (7,) pose algebra.
"""

from lovmm.core.stdio import quiet_stdio

with quiet_stdio():  # PyBullet prints a build banner on import; keep CLI output to our own lines
    import pybullet  # noqa: F401
