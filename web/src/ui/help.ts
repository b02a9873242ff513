// The shortcut overlay (? or F1), generated from the one shortcut table.

import { SHORTCUTS } from "../keys";
import { button, h } from "./dom";

export function helpOverlay(): { el: HTMLElement; toggle(open?: boolean): void; readonly open: boolean } {
  const groups = [...new Set(SHORTCUTS.map((s) => s.group))];
  const close = button("×", "help-close", () => toggle(false), { class: "icon-btn", "aria-label": "Close help" });
  const card = h("div", { class: "help-card", role: "dialog", "aria-modal": "true", "aria-label": "Keyboard shortcuts" },
    h("div", { class: "inline" }, h("h2", {}, "Keyboard shortcuts"), h("span", { class: "spacer" }), close),
    h("div", { class: "help-grid" }, ...groups.map((g) => h("div", { class: "help-group" }, h("h3", {}, g),
      h("dl", {}, ...SHORTCUTS.filter((s) => s.group === g).flatMap((s) => [
        h("dt", {}, ...s.keys.flatMap((k, i) => [i ? " / " : "", h("kbd", {}, k)])), h("dd", {}, s.label)]))))),
    h("p", { class: "muted small" }, "Shortcuts are ignored while a text field has focus."));
  const el = h("div", { class: "help-overlay", "data-testid": "help", hidden: true, onclick: (e: Event) => { if (e.target === el) toggle(false); } }, card);
  function toggle(open = el.hidden): void {
    el.hidden = !open;
    if (open) close.focus();
  }
  return { el, toggle, get open() { return !el.hidden; } };
}
