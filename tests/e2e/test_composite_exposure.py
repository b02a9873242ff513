"""The exported composite keeps the photo whatever the view's exposure, and the view settings
(exposure, backdrop) come back after a reload (docs/compositing.md, "Exposure").

One server on the example bunny with a photo as its plate; the page darkens the view by a
stop, exports the composite PNG, then reloads.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from envpaint.workflow import example_project_path

from .conftest import open_designer, start_server
from .test_composite import H, W, _plate_pixels, _png
from .ui import export_composite, wait_view_current
from .ui import testid as sel

pytestmark = pytest.mark.slow  # SwiftShader: a glossy bunny, a composite, a reload

EV = -1.0


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    folder = tmp_path_factory.mktemp("exposure")
    (folder / "plates").mkdir()
    photo = _plate_pixels(seed=11)
    (folder / "plates" / "photo.png").write_bytes(_png(photo))
    doc = json.loads(example_project_path().read_text())
    doc["composite"] = {"plate": "plates/photo.png", "antialias": 1}
    project = folder / "design.json"
    project.write_text(json.dumps(doc, indent=2))
    server = start_server(project)
    yield server, photo
    server.stop()


def _set_exposure(page, stops: float) -> None:
    field = page.locator(sel("exposure-value"))
    field.fill(str(stops))
    field.press("Enter")
    page.wait_for_function(f"window.envpaint.exposure === {stops}")


def test_the_photo_is_kept_at_minus_one_ev_and_the_view_comes_back(browser, served, tmp_path):
    from envpaint.composite.render import composite_project
    from envpaint.composite.spec import load_composite_project

    server, photo = served
    page = open_designer(browser, server.url)
    try:
        page.wait_for_function("window.envpaint.plateMode()")
        _set_exposure(page, EV)
        wait_view_current(page)
        png = np.asarray(Image.open(export_composite(page, tmp_path, fmt="png")).convert("RGB"))
        assert png.shape == (H, W, 3)

        # where the photo must be untouched: every pixel the engine's composite leaves to it
        project, spec = load_composite_project(server.project)
        result, _ = composite_project(project, spec)
        outside = result.plate_exact
        assert outside.mean() > 0.3, outside.mean()
        changed = (png[outside] != photo[outside]).any(axis=1)
        print(f"at {EV:+} EV: {changed.mean():.1%} of the photo's pixels outside the object "
              "and its shadow differ from the photo")
        assert not changed.any()
        # and the object is there, drawn at the photo's exposure (the view's plays no part)
        assert (png != photo).any(axis=2).mean() > 0.02

        # the view settings are the project's: a reload brings them back
        page.wait_for_function(f"window.envpaint.state.view && "
                               f"window.envpaint.state.view.exposure === {EV}")
        page.reload()
        page.wait_for_function("window.envpaint && window.envpaint.ready === true",
                               timeout=180_000)
        page.wait_for_function("window.envpaint.plateMode()")
        assert page.evaluate("window.envpaint.exposure") == EV
        assert float(page.locator(sel("exposure-value")).input_value()) == EV
        assert page.locator(sel("backdrop")).input_value() == "photo"
        saved = json.loads(server.project.read_text())
        assert saved["view"]["exposure"] == EV
    finally:
        page.close()
