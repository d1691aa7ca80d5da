"""The two-stream 6-DoF manipulation model: plugins, networks, LightningModules, agent loading.

Where things are:

* ``encoders`` (spatial / semantic image encoders and their stream interface),
  ``text_encoders``, ``fusion``, ``crops``, ``heads``: the registered plugins;
* ``streams``: the two-stream FCN and the pick / place networks assembled from plugins;
* ``modules``: ``PickModule``, ``PlaceModule``, ``SE3Module``, ``LOVMMModule`` (LightningModules);
* ``loading``: ``load_agent(ckpt_path)`` (a trained model from a checkpoint) and
  ``model_from_configs(configs)`` (an untrained one from ``lovmm fit`` configs);
  ``weights``: pretrained-weight resolution; ``cli``: ``lovmm fit | validate | test | predict``.

Heavy imports (lightning) happen on first use of those names.
"""

from __future__ import annotations

from typing import Any

_LAZY = {
    "PickModule": "lovmm.models.modules",
    "PlaceModule": "lovmm.models.modules",
    "SE3Module": "lovmm.models.modules",
    "LOVMMModule": "lovmm.models.modules",
    "CheckpointMismatchError": "lovmm.models.checkpoints",
    "load_agent": "lovmm.models.loading",
    "model_from_configs": "lovmm.models.loading",
    "read_checkpoint": "lovmm.models.loading",
    "PretrainedWeightsError": "lovmm.models.weights",
}

__all__ = [
    "CheckpointMismatchError",
    "LOVMMModule",
    "PickModule",
    "PlaceModule",
    "PretrainedWeightsError",
    "SE3Module",
    "load_agent",
    "model_from_configs",
    "read_checkpoint",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'lovmm.models' has no attribute {name!r}")
