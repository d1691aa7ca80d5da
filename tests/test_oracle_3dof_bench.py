"""benchmarks/oracle_3dof.py: the yaw-only pose keeps yaw and drops roll and pitch."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def test_yaw_only_drops_roll_and_pitch(load_benchmark):
    mod = load_benchmark("oracle_3dof")
    for roll, pitch, yaw in [(0.3, -0.4, 1.2), (0.0, 0.0, -2.5), (-0.5, 0.2, 3.0)]:
        q = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat()
        out = Rotation.from_quat(mod.yaw_only(q)).as_euler("xyz")
        assert abs(out[0]) < 1e-9 and abs(out[1]) < 1e-9
        expected = yaw  # R = Rz(yaw) Ry(pitch) Rx(roll): the yaw of the ZYX split
        assert np.isclose(np.angle(np.exp(1j * (out[2] - expected))), 0.0, atol=1e-9)
