"""The view follows at once: after an idle spell, a change reaches the canvas in the next frame.

Counted in frames, not timed: the page counts the browser's animation frames from the change
to the first one whose canvas shows it, and the frames the view drew meanwhile.
"""

from __future__ import annotations

from .conftest import screen
from .ui import choose_tool, idle_view
from .ui import testid as sel

IDLE_S = 6.0
BUNNY_CENTRE = (0.0, 0.45, 0.1)

# Counts animation frames until CHANGED (the page's state, `e` = window.envpaint) holds, then
# until SHOWN (what the view drew, `f` = e.frames()) does.
COUNT_FRAMES = """() => {
    const e = window.envpaint;
    const before = e.frames();
    const log = { ticks: 0, changedAt: -1, shownAt: -1, framesBefore: before.frames,
                  framesShown: -1, exposureBefore: e.exposure, inputAt: 0, drawnAt: 0 };
    window.__latency = log;
    for (const type of ["keydown", "pointerdown"]) {
        window.addEventListener(type, () => { log.inputAt = performance.now(); },
                                { once: true, capture: true });
    }
    const tick = () => {
        log.ticks++;
        const f = e.frames();
        if (log.changedAt < 0 && (CHANGED)) log.changedAt = log.ticks;
        if (log.changedAt >= 0 && (SHOWN)) {
            Object.assign(log, { shownAt: log.ticks, framesShown: f.frames, drawnAt: f.at });
            return;
        }
        requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
}"""


def _frames_to_show(page, act, *, changed: str, shown: str) -> dict:
    """Idle, then ``act``; the counter's log once the view has drawn the change."""
    idle_view(page, IDLE_S)
    page.evaluate(COUNT_FRAMES.replace("CHANGED", changed).replace("SHOWN", shown))
    act()
    page.wait_for_function("window.__latency.shownAt >= 0", timeout=120_000)
    log = page.evaluate("window.__latency")
    log["late"] = log["shownAt"] - log["changedAt"]
    log["drawn"] = log["framesShown"] - log["framesBefore"]
    print(f"\nidle {IDLE_S:.0f} s, then a change: shown {log['late']} animation frame(s) after "
          f"it, {log['drawn']} frame(s) drawn, {log['drawnAt'] - log['inputAt']:.0f} ms from "
          "the input to the draw")
    return log


def _at_once(log: dict) -> None:
    # the view's frame for the change is drawn in the animation frame right after it (the
    # counter sees it one frame on when its own callback ran first), and it is the first drawn
    assert log["late"] <= 1, f"the change reached the canvas {log['late']} frames late"
    assert log["drawn"] == 1, log


def test_after_an_idle_spell_an_exposure_change_shows_in_the_next_frame(page):
    page.locator(sel("viewport-canvas")).focus()  # keys go to the shortcuts, not a field
    log = _frames_to_show(page, lambda: page.keyboard.press("-"),  # half a stop down
                          changed="e.exposure !== log.exposureBefore",
                          shown="f.exposure === e.exposure")
    assert page.evaluate("window.envpaint.exposure") == log["exposureBefore"] - 0.5
    _at_once(log)


def test_after_an_idle_spell_the_stroke_trail_shows_as_soon_as_painting_starts(page):
    choose_tool(page, "diffuse")
    x, y = screen(page, BUNNY_CENTRE)
    page.mouse.move(x, y)
    try:
        log = _frames_to_show(page, page.mouse.down, changed="e.trail() > 0", shown="f.trail > 0")
    finally:
        page.keyboard.press("Escape")  # drop the stroke: nothing is recorded
        page.mouse.up()
    _at_once(log)
