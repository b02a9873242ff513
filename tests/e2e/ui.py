"""The designer's controls, as a user works them (selectors are listed in web/README.md)."""

from __future__ import annotations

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
    with page.expect_download(timeout=120_000) as download:
        page.locator(testid("export-button")).click()
    target = folder / download.value.suggested_filename
    download.value.save_as(target)
    return target


def upload_mesh(page, path: Path) -> None:
    page.locator(testid("mesh-file")).set_input_files(str(path))


def message_text(page) -> str:
    return page.locator(testid("message")).inner_text()
