"""The 'fixed' frame: the fixed layer (a base HDRI, envpaint/base, issue 14, and the placed
lights, issue 15) shaded at the committed rotation, as the pages get it
(envpaint.viewport.fixed.fixed_payload).

``fixed_key(doc)`` names what such a frame shows: the design, its base, its lights not
hidden and the committed rotation (None with neither base nor lights, which is what a
page has after a scene frame). The
session sends a new frame whenever the key changes, outside rotate drags: building one
casts the layer's visibility rays (``Design.fixed_at``, a second or more), so a drag
shows the lobes alone and the release is shaded once. A drag never asks for it: its
frames read ``design.lighting``, the environment preview and the exporter only.
"""

from __future__ import annotations

import time
import weakref
from typing import Any

import numpy as np

from envpaint.document import Document
from envpaint.server.frames import encode_frame
from envpaint.viewport.fixed import fixed_payload

#: (design, base, lights, committed rotation), the first two by identity (weak: a dropped
#: base is not kept alive by the frame the pages last saw)
FixedKey = tuple[Any, ...] | None


def fixed_key(doc: Document) -> FixedKey:
    design = doc.design
    lights = tuple((lid, p.light) for lid, p in design.lights.items() if not p.hidden)
    if design.base is None and not lights:
        return None
    rotation = tuple(float(a) for a in doc.project.lighting.rotation)
    base = None if design.base is None else weakref.ref(design.base)
    return weakref.ref(design), base, lights, rotation


def fixed_frame(doc: Document) -> tuple[FixedKey, bytes, float]:
    """(key, frame bytes, milliseconds to build it) for the committed design; on the
    design's worker thread, with no drag or preview in the design."""
    t0 = time.perf_counter()
    key = fixed_key(doc)
    design = doc.design
    angles = np.array(doc.project.lighting.rotation, np.float64)
    meta: dict[str, Any] | None = None
    arrays: dict[str, np.ndarray] = {}
    fixed = design.fixed_at(angles)
    if fixed is not None:
        meta, arrays = fixed_payload(design, fixed)
    frame = encode_frame({"type": "fixed", "revision": doc.revision,
                          "rotation": [float(a) for a in angles], "fixed": meta}, arrays)
    return key, frame, (time.perf_counter() - t0) * 1e3
