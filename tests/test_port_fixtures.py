"""tests/fixtures/ports.json is what the Python that the page's TypeScript ports gives now.

web/tests/ports.test.ts reads the same file and checks the TypeScript against it, so a change
on either side that the other does not follow fails one of the two suites.
"""

from __future__ import annotations

import json

from tests.port_fixtures import FIXTURE, build, numbers_close

# Inputs are fixed and every number is a few float64 operations (exp of a 3-term dot product
# times sharpness ~ 16, trig, a 42-term sum), so another libm or BLAS moves it by at most
# ~ 16 * 3 * 2^-53 ~ 5e-15 relative; a real change of the maths moves it by far more.
RTOL = 1e-13


def test_the_fixture_is_what_the_python_gives():
    written = json.loads(FIXTURE.read_text())
    problems = numbers_close(build(), written, RTOL)
    assert not problems, ("tests/fixtures/ports.json is stale (rewrite it with "
                          "`.venv/bin/python -m tests.port_fixtures` if the change is meant):\n"
                          + "\n".join(problems[:10]))


def test_the_comparison_sees_a_drift():
    written = json.loads(FIXTURE.read_text())
    drifted = json.loads(FIXTURE.read_text())
    drifted["lobe_table"]["values"][3][7] *= 1 + 1e-9
    drifted["plate_camera"]["cases"][1]["pitch"] = None
    problems = numbers_close(drifted, written, RTOL)
    assert [p.split(":")[0] for p in problems] == [".plate_camera.cases[1].pitch",
                                                   ".lobe_table.values[3][7]"]
