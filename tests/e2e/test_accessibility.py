"""Every control of the designer has an accessible name (issue 12, item 7): a label, an
aria-label, aria-labelledby, a title or its own text; an id or a field key is not a name."""

from __future__ import annotations

NAMES = """els => els.map(el => {
    const text = s => (s || "").replace(/\\s+/g, " ").trim();
    const by = (el.getAttribute("aria-labelledby") || "").split(/\\s+/).filter(Boolean)
        .map(id => text(document.getElementById(id)?.textContent)).join(" ");
    const labels = Array.from(el.labels || []).map(l => text(l.textContent)).join(" ");
    const own = el.tagName === "BUTTON" ? text(el.textContent) : "";
    const name = text(el.getAttribute("aria-label")) || text(by) || labels || own
        || text(el.getAttribute("title"));
    return {name, id: el.id, testid: el.dataset.testid || "", tag: el.tagName.toLowerCase(),
            type: el.getAttribute("type") || ""};
})"""


def test_every_control_has_an_accessible_name(page):
    controls = page.locator("input:not([type=hidden]):not([hidden]), button, select, textarea")
    found = controls.evaluate_all(NAMES)
    assert len(found) > 40, len(found)  # the whole page, every panel
    unnamed = [c for c in found if not c["name"]]
    # a raw id or field key ("albedo of object 1") is not a name a user reads
    raw = [c for c in found if c["name"] and (c["name"] in (c["id"], c["testid"])
                                             or c["name"][0].islower())]
    assert not unnamed, "controls without an accessible name: " + ", ".join(
        f"{c['tag']}[{c['type']}] {c['testid'] or c['id']}" for c in unnamed)
    assert not raw, "controls named by a raw id: " + ", ".join(c["name"] for c in raw)
