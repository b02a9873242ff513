// An in-page confirmation dialog (no native confirm(): it would block the page and the tests).

import { button, h } from "./dom";

export function confirmDialog(title: string, message: string, okLabel = "Go ahead"): Promise<boolean> {
  return new Promise((resolve) => {
    const done = (ok: boolean) => { overlay.remove(); window.removeEventListener("keydown", onKey, true); resolve(ok); };
    const ok = button(okLabel, "confirm-ok", () => done(true), { class: "btn primary" });
    const cancel = button("Cancel", "confirm-cancel", () => done(false));
    const overlay = h("div", { class: "help-overlay", "data-testid": "confirm-dialog" },
      h("div", { class: "help-card confirm-card", role: "alertdialog", "aria-modal": "true", "aria-label": title },
        h("h2", {}, title),
        h("p", { "data-testid": "confirm-message" }, message),
        h("div", { class: "inline end" }, cancel, ok)));
    const onKey = (e: KeyboardEvent) => {
      if (e.key === "Escape") { e.stopPropagation(); e.preventDefault(); done(false); }
    };
    window.addEventListener("keydown", onKey, true);
    document.body.append(overlay);
    ok.focus();
  });
}
