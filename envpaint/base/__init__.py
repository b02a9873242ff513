"""A base HDRI at full resolution under the solved lights (issue 14): the image
(``BaseMap``), what the lobes cannot hold of it (``FixedLayer``) and that layer's exact
shading (``FixedShading``)."""

from envpaint.base.image import BaseMap
from envpaint.base.layer import FixedLayer, base_projection

__all__ = ["BaseMap", "FixedLayer", "base_projection"]
