"""benchmarks/oracle_3dof.py: the yaw-only pose keeps yaw and drops roll and pitch."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "oracle_3dof.py"


def test_yaw_only_drops_roll_and_pitch():
    spec = importlib.util.spec_from_file_location("oracle_3dof", PATH)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    for roll, pitch, yaw in [(0.3, -0.4, 1.2), (0.0, 0.0, -2.5), (-0.5, 0.2, 3.0)]:
        q = Rotation.from_euler("xyz", [roll, pitch, yaw]).as_quat()
        out = Rotation.from_quat(mod.yaw_only(q)).as_euler("xyz")
        assert abs(out[0]) < 1e-9 and abs(out[1]) < 1e-9
        expected = yaw  # R = Rz(yaw) Ry(pitch) Rx(roll): the yaw of the ZYX split
        assert np.isclose(np.angle(np.exp(1j * (out[2] - expected))), 0.0, atol=1e-9)
