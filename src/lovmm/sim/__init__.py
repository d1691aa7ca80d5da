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
  poses; its ``StepResult`` is ``lovmm.core.step``'s); ``household_env``: ``OvmmEnv`` (``drive``
  along a planned path, the robot's own view; planning is ``lovmm.nav``'s); ``drive``: the
  ``BaseController`` that follows a path with collision checks;
  ``demos``: the tabletop oracle's ``generate_episode`` and ``split_seed`` (the ``lovmm demos``
  verb and the household oracle and demonstrations D_i, which use the agent, are ``lovmm.demos``);
  ``poses``: (7,) pose algebra.

Nothing here imports the map, navigation, the agent or the evaluation (the import-linter
contract in ``pyproject.toml``).
"""

from lovmm.core.stdio import quiet_stdio

with quiet_stdio():  # PyBullet prints a build banner on import; keep CLI output to our own lines
    import pybullet  # noqa: F401
