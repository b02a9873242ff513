"""What the designer's viewport draws, as data: the PRT shader's arrays (``payload``), the
tables and BRDF parameters they hold (``tables``, ``brdf``), the base HDRI's fixed layer
(``fixed``), a numpy model of the shader (``shader_model``, ``fixed_model``, ``brdf_model``)
and the environment panel's lat-long preview (``environment``).

Nothing here knows the WebSocket: the server frames these arrays, tests and benchmarks use
them directly. The shader itself is web/src/prt; docs/viewport.md describes both sides.
"""

from envpaint.viewport.environment import ENV_SIZE, EnvironmentPreview
from envpaint.viewport.payload import scene_payload

__all__ = ["ENV_SIZE", "EnvironmentPreview", "scene_payload"]
