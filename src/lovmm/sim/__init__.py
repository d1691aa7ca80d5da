"""The PyBullet simulator: world, mobile suction robot, objects, tasks, env and demonstrations."""

from lovmm.sim._stdio import quiet_stdio

with quiet_stdio():  # PyBullet prints a build banner on import; keep CLI output to our own lines
    import pybullet  # noqa: F401
