"""A design being edited: ``Document`` (the design, its project file, undo and redo,
autosave with kept versions, previews, the rotate drag, the plate and the composite), and
``document_path`` (which file ``envpaint serve`` opens). Usable from Python, the CLI and
the designer's server alike; nothing here knows the WebSocket.

    doc = Document.open("look.json")
    sid = doc.add_stroke({"brush": "diffuse", "color": [1, 0.5, 0.2], "points": [p],
                          "radius": 0.1, "eye": eye})    # solved, then saved
    doc.undo()                                           # bit-identical lights again
"""

from envpaint.document.building import Cancelled, NeedsConfirmation
from envpaint.document.composite import FORMATS, CompositeJob, CompositeView, render_job
from envpaint.document.core import Document
from envpaint.document.history import HISTORY_LIMIT, Snapshot
from envpaint.document.strokes import default_name, stroke_attainment
from envpaint.document.workspace import document_path, fit_transform

__all__ = ["FORMATS", "HISTORY_LIMIT", "Cancelled", "CompositeJob", "CompositeView", "Document",
           "NeedsConfirmation", "Snapshot", "default_name", "document_path", "fit_transform",
           "render_job", "stroke_attainment"]
