"""Model tests run on one thread with a fixed seed (the machine is shared)."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture(autouse=True)
def _one_thread():
    old = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny models do not need more, and others share the cores
    torch.manual_seed(0)
    yield
    torch.set_num_threads(old)
