"""The designer's controls, as a user works them (selectors are listed in web/README.md)."""

from __future__ import annotations

import json
import time
from pathlib import Path


def testid(name: str) -> str:
    return f"[data-testid={name}]"


def choose_tool(page, tool: str) -> None:
    page.locator(testid(f"tool-{tool}")).click()
    page.wait_for_function(f"window.envpaint.tool === '{tool}'")


def set_colour(page, hex_colour: str, *, intensity: float = 1.0) -> None:
    """Type an sRGB hex colour and an HDR intensity into the brush panel."""
    for name, value in (("colour-hex", hex_colour), ("intensity-value", str(intensity))):
        field = page.locator(testid(name))
        field.fill(value)
        field.press("Enter")
        field.blur()


def orbit(page, *, pixels: float) -> None:
    """Right-drag across the viewport, which orbits the camera with any tool."""
    box = page.locator(testid("viewport-canvas")).bounding_box()
    x, y = box["x"] + box["width"] * 0.85, box["y"] + box["height"] * 0.15
    before = page.evaluate("window.envpaint.cameraEye()")
    page.mouse.move(x, y)
    page.mouse.down(button="right")
    page.mouse.move(x - pixels, y, steps=8)
    page.mouse.up(button="right")
    page.wait_for_function("e => { const n = window.envpaint.cameraEye();"
                           " return Math.hypot(n[0]-e[0], n[1]-e[1], n[2]-e[2]) > 1e-3; }",
                           arg=before)


def export_environment(page, folder: Path, *, fmt: str, width: int, preset: str) -> Path:
    page.locator(testid("export-format")).select_option(fmt)
    page.locator(testid("export-width")).select_option(str(width))
    page.locator(testid("export-preset")).select_option(preset)
    return download(page, "export-button", folder, timeout=120_000)


def download(page, button: str, folder: Path, *, timeout: float) -> Path:
    """Click the button, save the file it downloads into ``folder`` under its own name."""
    with page.expect_download(timeout=timeout) as started:
        page.locator(testid(button)).click()
    target = folder / started.value.suggested_filename
    started.value.save_as(target)
    return target


def upload_mesh(page, path: Path) -> None:
    page.locator(testid("mesh-file")).set_input_files(str(path))


def message_text(page) -> str:
    return page.locator(testid("message")).inner_text()


# ------------------------------------------------------------------ the Photo panel


def load_plate_file(page, path: Path) -> None:
    """Load a photo as the background plate through the Photo panel's file input."""
    page.locator(testid("plate-file")).set_input_files(str(path))


def canvas_box(page) -> dict:
    return page.locator(testid("viewport-canvas")).bounding_box()


def picked_colour(page) -> list[float]:
    """The last colour picked from the plate, linear, at full precision."""
    return json.loads(page.locator(testid("plate-picked")).get_attribute("data-linear"))


def plate_pixel_under(box: dict, cx: float, cy: float, width: int, height: int) -> list[int]:
    """The plate pixel (centres at integers) under client (cx, cy) over ``box`` showing a
    width x height plate: the rule the page uses."""
    fx, fy = (cx - box["x"]) / box["width"], (cy - box["y"]) / box["height"]
    return [min(width - 1, max(0, round(fx * width - 0.5))),
            min(height - 1, max(0, round(fy * height - 0.5)))]


def pick_on_plate(page, target: str, x: int, y: int, width: int, height: int
                  ) -> tuple[list[int], list[float]]:
    """Click (at whole client pixels) near the centre of plate pixel (x, y) on ``target``
    (the Photo panel's thumbnail, or the viewport canvas with the eyedropper); returns the
    pixel under the click and the colour picked there, once the engine has answered."""
    element = page.locator(testid(target))
    element.scroll_into_view_if_needed()
    box = element.bounding_box()
    cx = round(box["x"] + (x + 0.5) / width * box["width"])
    cy = round(box["y"] + (y + 0.5) / height * box["height"])
    before = page.locator(testid("plate-picked")).get_attribute("data-pixel")
    page.mouse.click(cx, cy)
    page.wait_for_function("b => (document.querySelector('[data-testid=plate-picked]')"
                           ".dataset.pixel ?? null) !== b", arg=before, timeout=30_000)
    pixel = json.loads(page.locator(testid("plate-picked")).get_attribute("data-pixel"))
    assert pixel == plate_pixel_under(box, cx, cy, width, height), (pixel, box, cx, cy)
    return pixel, picked_colour(page)


def export_composite(page, folder: Path, *, fmt: str) -> Path:
    page.locator(testid("composite-format")).select_option(fmt)
    return download(page, "composite-export", folder, timeout=180_000)


def wait_view_current(page) -> None:
    """Until the view shows the latest revision's lights."""
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision",
                           timeout=180_000)


def wait_fixed_shown(page) -> None:
    """Until the view shows the latest lights and the base HDRI's fixed layer at their
    rotation (the fixed frame follows the lighting one, and is rebuilt after a rotation)."""
    page.wait_for_function("window.envpaint.lightingRevision === window.envpaint.revision"
                           " && window.envpaint.fixedVisible()", timeout=300_000)


def drop_file(page, name: str, data: bytes, mime: str = "application/octet-stream") -> None:
    """Drop a file on the page, as dragging it from the desktop does."""
    page.evaluate("""([name, bytes, mime]) => {
        const dt = new DataTransfer();
        dt.items.add(new File([new Uint8Array(bytes)], name, { type: mime }));
        const root = document.getElementById("app");
        for (const type of ["dragenter", "dragover", "drop"]) {
            const init = { dataTransfer: dt, bubbles: true, cancelable: true };
            root.dispatchEvent(new DragEvent(type, init));
        }
    }""", [name, list(data), mime])


def idle_view(page, seconds: float, *, tries: int = 10) -> None:
    """Wait until the view has drawn no frame for ``seconds`` (no input meanwhile)."""
    drawn = page.evaluate("window.envpaint.frames().frames")
    for _ in range(tries):
        time.sleep(seconds)
        now = page.evaluate("window.envpaint.frames().frames")
        if now == drawn:
            return
        drawn = now
    raise AssertionError(f"the view kept drawing: never {seconds} s without a frame")


def export_map(server, width: int, preset: str):
    """The design's exported map as the page's Export gets it (GET /api/export, EXR)."""
    import urllib.request

    from envpaint.io.exr import parse_exr

    request = urllib.request.Request(
        f"{server.origin}/api/export?format=exr&width={width}&preset={preset}",
        headers={"X-Envpaint-Token": server.token})
    with urllib.request.urlopen(request, timeout=300) as answer:
        return parse_exr(answer.read())
