"""A stroke never waits for the fine glossy table (issue 14): while the table is being built
the designer shows the coarse solve, and the refined one once it is built.

The table's build is slow by construction: ``object_tables`` as the refinement calls it
waits for an event the test sets (then gives the coarse basis's table, cached by the
precompute, so that the test does not spend the 16-22 s of a real lam 250 build).
"""

from __future__ import annotations

import dataclasses
import threading
import time

import numpy as np
import pytest

from envpaint.document import Document
from envpaint.maths.srbf import SRBFBasis
from envpaint.project import load_project, save_project
from envpaint.refine import rows as fine_rows
from tests.server.conftest import ON_BUNNY, dist, new_project, run, served, stroke
from tests.tolerance import exact


@pytest.fixture
def slow_table(monkeypatch):
    """The fine tables' build waits for the returned event."""
    built = threading.Event()
    real = fine_rows.object_tables
    coarse = SRBFBasis.icosahedral(162).sharpness

    def slow(material, sharpness, cache):
        built.wait(120)
        return real(material, coarse, cache)

    monkeypatch.setattr(fine_rows, "object_tables", slow)
    yield built
    built.set()


def _refined_project(tmp_path):
    path = new_project(tmp_path / "project")
    project = load_project(path)
    save_project(path, dataclasses.replace(
        project, lighting=dataclasses.replace(project.lighting, refine=True)))
    return path


__all__ = ["dist"]  # the stand-in page (a fixture of the server tests)

SPECULAR = stroke((3.0, 2.8, 2.5), ON_BUNNY, 0.04, "specular")


def test_a_stroke_is_solved_coarse_while_the_table_builds_then_refined(tmp_path, slow_table):
    doc = Document.open(_refined_project(tmp_path))  # its replay does not wait either
    d = doc.design
    assert d.refinement is not None and not d.wait_for_tables and doc.refining
    t0 = time.perf_counter()
    doc.add_stroke(SPECULAR)
    waited = time.perf_counter() - t0
    assert waited < 10.0  # the build would hold it for the test's 120 s
    assert doc.refining and d.fine is None and not doc.refine_due()
    coarse = d.coefficients.copy()
    exact(coarse, d.solver.solve())  # the plain design's solve, exactly
    slow_table.set()
    d.refinement.warm_in_background().join(60)
    assert doc.refine_due()
    doc.show_refined()
    assert not doc.refining and d.fine is not None and len(d.fine.fine)
    assert doc.history.current.fine is d.fine
    exact(doc.history.current.coefficients, d.coefficients)
    assert np.abs(d.coefficients - coarse).max() > 0


def test_the_session_answers_at_once_and_pushes_the_refined_lights(tmp_path, dist, slow_table):
    doc = Document.open(_refined_project(tmp_path))

    async def go():
        async with served(doc, dist) as srv:
            try:
                client = await srv.client()
                t0 = time.perf_counter()
                got = await client.change({"type": "stroke.add", "stroke": SPECULAR})
                answered = time.perf_counter() - t0
                waiting = doc.refining
                coarse = got["lighting"]["_arrays"]["coeffs"].copy()
                quiet = await client.quiet(0.6)  # nothing new while the table is built
                slow_table.set()
                later = await client.until(lambda m: m["type"] == "lighting", timeout=30)
                refined = later[-1]["_arrays"]["coeffs"]
                states = [m for m in later if m["type"] == "state"]
                # the lighting frames carry the fine lobes for the view (viewport/fine.py)
                fine = (got["lighting"]["fine"], later[-1]["fine"], later[-1]["_arrays"])
                return (answered, waiting, coarse, quiet, refined, states,
                        srv.running.session.stats.refined_frames, fine)
            finally:
                slow_table.set()  # nothing may wait for the build when the server stops
                await client.close()

    answered, waiting, coarse, quiet, refined, states, frames, fine = run(go())
    assert answered < 10.0 and waiting
    shown = doc.design.fine
    assert fine[0] is None and shown is not None and fine[1]["count"] == len(shown.fine) > 0
    assert fine[2]["fineAxes"].shape == (fine[1]["count"], 3)
    assert not [m for m in quiet if m["type"] == "lighting"]
    assert frames == 1 and len(states) == 1 and later_refined(refined, doc)
    assert np.abs(refined - coarse).max() > 0


def later_refined(coeffs, doc) -> bool:
    """The pushed lights are the refined design's displayed ones."""
    exact(coeffs, doc.design.lighting.astype(np.float32))
    return doc.design.fine is not None and not doc.refining


def test_undo_shows_the_refined_lights_of_the_step_it_returns_to(tmp_path, slow_table):
    """A step refined after its stroke (show_refined) comes back with its own fine lights
    exactly; a step recorded while the table was being built comes back refined (solved
    again), not as the coarse solve it was shown with."""
    doc = Document.open(_refined_project(tmp_path))
    d = doc.design
    doc.add_stroke(SPECULAR)
    slow_table.set()
    assert d.refinement is not None
    d.refinement.warm_in_background().join(60)
    doc.show_refined()
    refined, coeffs = d.fine, d.coefficients.copy()
    doc.add_stroke(stroke((5.0, 4.0, 3.0), [0.146, 0.5187, 0.2803], 0.04, "specular"))
    assert d.fine is not refined
    doc.undo()
    assert d.fine is refined
    exact(d.coefficients, coeffs)
    doc.undo()  # the opened design, recorded while the example's strokes were solved coarse
    assert doc.history.current.fine is None and d.fine is not None and not doc.refining


@pytest.mark.slow  # builds (or reads) the example's real fine table: 11-22 s on an empty cache
def test_a_dropped_preview_leaves_the_refinement_as_committed(tmp_path):
    """A preview of a specular stroke asks for fine lobes; dropping it takes them out of
    the refinement and puts the committed fine lights back (fails if the preview's stroke
    stays registered in the refinement)."""
    doc = Document.open(_refined_project(tmp_path))
    d = doc.design
    assert d.refinement is not None
    d.refinement.warm_in_background().join(300)
    doc.show_refined() if doc.refine_due() else None
    committed, keys = d.fine, list(d.refinement.keys)
    doc.preview(SPECULAR)
    assert len(d.refinement.keys) == len(keys) + 1
    doc.clear_preview()
    assert d.refinement.keys == keys and d.fine is committed
    doc.add_stroke(stroke((1.0, 0.9, 0.8), ON_BUNNY, 0.05))  # a solve without the preview's
    assert all(k in doc.design.strokes for k in d.refinement.keys)
