"""The PyBullet simulator: world, mobile suction robot, objects, tasks, env and demonstrations."""
