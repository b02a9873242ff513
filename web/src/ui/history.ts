// Versions panel: the project file's kept versions (every autosave keeps the one before it;
// the server keeps the last 20) and a Restore button each. A restore is one undoable change,
// so Undo brings back the design from before it. The list refreshes when the page connects
// and shortly after the design changes.

import type { App } from "../app";
import type { HistoryListing, VersionInfo } from "../protocol.gen";
import { button, h } from "./dom";
import { versionLabel } from "./files";

/** Dispatched on window when a version was kept on demand (Ctrl+S): the list refreshes. */
export const VERSION_KEPT = "envpaint:version-kept";

const REFRESH_AFTER_CHANGE_MS = 1500;

export function historyPanel(app: App): HTMLElement {
  const { conn, store, messages } = app;
  const list = h("ul", { class: "stroke-list", "data-testid": "version-list", "aria-label": "Kept versions" });
  const empty = h("p", { class: "muted small empty", "data-testid": "version-empty" }, "No kept versions yet: every change saves the project and keeps the file as it was.");
  const notes = h("p", { class: "muted small", "data-testid": "version-notes", hidden: true });
  let timer: ReturnType<typeof setTimeout> | null = null;

  const restore = (v: VersionInfo) => {
    conn.request({ type: "history.restore", version: v.number }).reply.then((reply) => {
      // a scene that needs a long precompute is answered by "confirm": the session asks
      if ((reply as { type: string }).type === "ack") messages.info(`Restored ${versionLabel(v)}. Undo brings back the design before it.`);
    }, app.fail);
  };

  const rowFor = (v: VersionInfo): HTMLElement => h("li", { class: "stroke-row", "data-testid": "version-row", "data-version": String(v.number) },
    h("span", { class: "stroke-name" }, versionLabel(v)),
    h("span", { class: "spacer" }),
    h("span", { class: "muted small" }, `${Math.max(1, Math.round(v.size / 1024))} kB`),
    button("Restore", "version-restore", () => restore(v), { class: "btn small", title: `Make version #${v.number} the design (undoable)` }),
  );

  const refresh = () => {
    if (timer) { clearTimeout(timer); timer = null; }
    if (!conn.isOpen) return;
    conn.request({ type: "history.list" }).reply.then((reply) => {
      const listing = reply as unknown as HistoryListing;
      list.replaceChildren(...listing.versions.map(rowFor));
      empty.hidden = listing.versions.length > 0;
      notes.hidden = listing.notes.length === 0;
      notes.textContent = listing.notes.length ? `Skipped: ${listing.notes.join("; ")}` : "";
    }, app.fail);
  };

  store.on("connection", ({ status }) => { if (status === "open") refresh(); });
  window.addEventListener(VERSION_KEPT, refresh); // Ctrl+S

  store.on("state", () => {
    if (timer) clearTimeout(timer);
    timer = setTimeout(refresh, REFRESH_AFTER_CHANGE_MS);
  });

  return h("div", { class: "stack", "data-testid": "history-panel" },
    h("div", { class: "inline end" }, button("↻", "version-refresh", refresh, { class: "icon-btn", title: "Refresh the kept versions", "aria-label": "Refresh the kept versions" })),
    list, empty, notes,
  );
}
