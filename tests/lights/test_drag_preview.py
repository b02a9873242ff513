"""What a light drag shows (document/lights.py LIVE_DRAG) against the release's exact shading,
on the bundled GGX alpha 0.12 bunny: the committed fixed layer still shades the light at
its old place while the lobes carry P(new) - P(old). Measured here, per vertex towards the
eye, as the mean luminance over the vertices that mirror the old (new) place:

- at the old place the sharp core less its lobe blur stays (the ghost), as a share of what
  the light gave there: 1.6 % for a 29-degree rectangle, 9.2 % for an 11-degree one (5.6 %
  and 22 % at the brightest vertex);
- at the new place the lobes give 98 % and 97 % of the exact highlight (blurred);
- on the diffuse ground the preview is 0.51 % and 0.36 % off the release (L1).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from envpaint.document import Document
from tests.server.conftest import EYE, ON_BUNNY, new_project

LUMINANCE = np.array([0.2126, 0.7152, 0.0722])
TURN = math.radians(35.0)


def turned(c, angle: float) -> list[float]:
    x, y, z = c
    cos, sin = math.cos(angle), math.sin(angle)
    return [cos * x + sin * z, y, -sin * x + cos * z]


def mirrors(doc: Document, centre, degrees: float = 12.0) -> np.ndarray:
    d = doc.design
    p, n = d.scene.vertices, d.scene.normals
    v = np.asarray(EYE) - p
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    r = 2 * np.sum(n * v, axis=1, keepdims=True) * n - v
    return np.nonzero((np.sum(n * v, axis=1) > 0.2)
                      & (r @ np.asarray(centre) > math.cos(math.radians(degrees))))[0]


def shown(doc: Document, fixed, extra: np.ndarray | None) -> np.ndarray:
    """(N,) luminance the view shows: the lobes (plus ``extra``) with the fixed layer
    ``fixed`` (Design.radiance's sum)."""
    d = doc.design
    lights = d.lighting if extra is None else d.lighting + extra
    eye = np.asarray(EYE)
    rgb = d.transfer.radiance(lights - fixed.layer.lobes, eye)
    rgb += fixed.base_radiance(np.arange(d.scene.n_vertices), eye)
    return rgb @ LUMINANCE


@pytest.fixture(scope="module", params=[0.5, 0.2], ids=["29deg", "11deg"])
def dragged(request, tmp_path_factory):
    path = new_project(tmp_path_factory.mktemp("ghost"))
    doc = json.loads(path.read_text())
    doc["strokes"] = []  # the lobes stay as they are: the release re-solves nothing
    path.write_text(json.dumps(doc))
    editor = Document.open(path)
    d = editor.design
    normal = d.scene.normals[d.nearest_vertex(np.array(ON_BUNNY))].tolist()
    lid = editor.add_light("reflection", ON_BUNNY, normal, EYE, shape="rectangle",
                           size=request.param, softness=0.02, intensity=20.0)
    start = editor.shown_light(lid).centre
    end = turned(start, TURN)
    held, old_fixed = editor.fixed_lights(), d.fixed
    exact_old = shown(editor, old_fixed, None)
    editor.preview_light(lid, centre=end)
    stand_in = editor.stand_in(held)
    preview = shown(editor, old_fixed, stand_in)
    lobes_only = shown(editor, old_fixed, None)  # the preview without the stand-in
    editor.update_light(lid, centre=end)
    exact_new = shown(editor, d.fixed, None)
    return editor, start, end, exact_old, preview, lobes_only, exact_new


@pytest.mark.slow  # two fixed layers shaded per light size (10-60 s each on a busy machine)
def test_the_preview_against_the_release(dragged):
    editor, start, end, exact_old, preview, lobes_only, exact_new = dragged
    old, new = mirrors(editor, start), mirrors(editor, end)
    ground = np.nonzero(editor.design.scene.vertex_object == len(editor.design.scene.objects)
                        - 1)[0]
    assert len(old) > 10 and len(new) > 10 and len(ground) > 100
    gave_old = float((exact_old - exact_new)[old].mean())  # what the light gave there
    ghost = float((preview - exact_new)[old].mean()) / gave_old
    ghost_max = float((preview - exact_new)[old].max()) / float((exact_old - exact_new)[old].max())
    reached = float((preview - exact_old)[new].mean()) / float((exact_new - exact_old)[new].mean())
    ground_error = float(np.abs(preview - exact_new)[ground].sum() / exact_new[ground].sum())
    ground_before = float(np.abs(lobes_only - exact_new)[ground].sum()
                          / exact_new[ground].sum())
    print(f"\nthe old place keeps {ghost:.1%} of the light's highlight (mean; {ghost_max:.1%} "
          f"at the brightest vertex); the new place shows {reached:.1%} of its exact "
          f"highlight; the ground is {ground_error:.2%} off the release "
          f"({ground_before:.2%} without the stand-in)")
    assert gave_old > 0.05  # the light lights the vertices measured (0.39 and 0.10)
    # measured 1.6 % and 9.2 % (mean), 5.6 % and 22 % at the brightest vertex: the lobes take
    # most of the old highlight out, not all of it (without the stand-in: all of it stays)
    assert 0.0 < ghost < 0.25 and ghost_max < 0.5
    assert reached > 0.8  # the highlight follows the cursor (98 % and 97 %; none without)
    # the diffuse ground: 0.51 % and 0.36 % off the release (1.9 % and 0.66 % without)
    assert ground_error < 0.01 and ground_error < ground_before
