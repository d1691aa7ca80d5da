"""The two-stream 6-DoF manipulation model: plugins, networks, LightningModules, agent loading.

Where things are:

* ``encoders`` (spatial / semantic image encoders and their stream interface),
  ``text_encoders``, ``fusion``, ``crops``, ``heads``: the registered plugins;
* ``streams``: the two-stream FCN and the pick / place networks assembled from plugins;
* ``modules``: ``PickModule``, ``PlaceModule``, ``SE3Module``, ``LOVMMModule`` (LightningModules);
* ``agent``: ``load_agent(ckpt_path)``; ``weights``: pretrained-weight resolution.

Heavy imports (lightning) happen on first use of those names.
"""

from __future__ import annotations

from typing import Any

_LAZY = {
    "PickModule": "lovmm.models.modules",
    "PlaceModule": "lovmm.models.modules",
    "SE3Module": "lovmm.models.modules",
    "LOVMMModule": "lovmm.models.modules",
    "CheckpointMismatchError": "lovmm.models.modules",
    "load_agent": "lovmm.models.agent",
    "PretrainedWeightsError": "lovmm.models.weights",
}

__all__ = ["CheckpointMismatchError", "LOVMMModule", "PickModule", "PlaceModule", "PretrainedWeightsError", "SE3Module", "load_agent"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'lovmm.models' has no attribute {name!r}")
