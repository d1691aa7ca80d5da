"""Household scenes (the SCENES registry): importing this package registers every scene."""

from lovmm.sim.scenes import seen, unseen  # noqa: F401  (registration on import)
from lovmm.sim.scenes.base import (  # noqa: F401
    HouseholdScene,
    Room,
    SceneBuilder,
    SceneError,
    SceneLayout,
    SceneWorkspace,
)
