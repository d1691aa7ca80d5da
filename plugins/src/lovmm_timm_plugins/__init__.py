"""lovmm plugins built on timm: importing this module registers them (entry point ``lovmm.plugins``).

Discovery must stay cheap: lovmm imports every ``lovmm.plugins`` entry point on the first
registry lookup of any kind (``lovmm parse`` and ``lovmm demos`` included), so this module only
registers a builder and imports torch and timm when an encoder is actually built.

``timm-spatial``: a spatial-stream encoder (stream interface of ``lovmm.models.encoders``) on a
timm CNN backbone created with ``features_only=True`` and ``pretrained=False`` (nothing is
downloaded), followed by a skip-connected upsampling decoder back to full resolution.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from lovmm.registry import ENCODERS

if TYPE_CHECKING:
    from lovmm_timm_plugins.encoder import TimmSpatialEncoder

__all__ = ["TimmSpatialEncoder", "timm_spatial"]


@ENCODERS.register("timm-spatial")
def timm_spatial(
    in_channels: int = 6,
    backbone: str = "resnet18",
    depth: int = 5,
    decoder_width: int = 256,
    min_width: int = 16,
) -> TimmSpatialEncoder:
    """Spatial stream on a timm CNN backbone (features_only, random init) + skip-connected decoder.

    ``backbone``: any timm model with ``features_only`` support (``resnet18``, ``resnet34``,
    ``efficientnet_b0``, ...); ``depth``: how many of its feature stages to use (3 stops at
    stride 8 for resnets, cheaper on small images); ``decoder_width``: channels of the coarsest
    decoder level, halved at each 2x upsampling down to ``min_width``.
    """
    from lovmm_timm_plugins.encoder import TimmSpatialEncoder

    return TimmSpatialEncoder(in_channels, backbone, depth, decoder_width, min_width)


def __getattr__(name: str):  # ``from lovmm_timm_plugins import TimmSpatialEncoder`` still works
    if name == "TimmSpatialEncoder":
        from lovmm_timm_plugins.encoder import TimmSpatialEncoder

        return TimmSpatialEncoder
    raise AttributeError(name)
