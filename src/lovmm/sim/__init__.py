"""The PyBullet simulator: world, mobile suction robot, objects, tasks, env and demonstrations.

- ``world``: ``World`` (a deterministic DIRECT client, ``SimObject`` table, orthographic
  heightmap rendering, ``render_scene`` for debugging);
- ``workspace``: ``Workspace`` frames that tasks build on;
- ``robot``: ``MobileSuctionRobot`` (generated URDF, kinematic arm, suction, the
  pick and place primitives) and ``suction_contact``;
- ``objects``: generators (blocks, boxes, bowls, shapes, kit boards, generic cuboid/cylinder/
  open-container/round-container/prism builders) and the named-mesh set, with seen/unseen splits;
- ``tasks``: the ``Task`` base class (API in ``tasks/base.py``) and one module per task;
- ``env``: ``TabletopEnv`` and ``StepResult``; ``demos``: ``generate_episode``, ``split_seed``
  and ``lovmm demos``; ``poses``: (7,) pose algebra.
"""

from lovmm.sim._stdio import quiet_stdio

with quiet_stdio():  # PyBullet prints a build banner on import; keep CLI output to our own lines
    import pybullet  # noqa: F401
