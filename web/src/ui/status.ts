// The status bar: the active tool's hint, the scene size, the last solve time, the revision.

import type { App } from "../app";
import { h } from "./dom";

export function statusBar(app: App, hint: () => string): HTMLElement {
  const { store } = app;
  const tool = h("span", { class: "status-hint", "data-testid": "status-hint" });
  const scene = h("span", { "data-testid": "status-scene" });
  const solve = h("span", { "data-testid": "status-solve" });
  const revision = h("span", { "data-testid": "status-revision" });
  const conn = h("span", { class: "conn", "data-testid": "status-connection" });
  store.on("tool", () => { tool.textContent = hint(); });
  store.on("cameraLocked", () => { tool.textContent = hint(); }); // the hint says so
  store.on("scene", ({ frame, arrays }) => {
    const n = (arrays.positions?.shape[0] ?? 0).toLocaleString();
    scene.textContent = `${frame.scene.objects.length} object${frame.scene.objects.length === 1 ? "" : "s"} · ${n} vertices · ${frame.scene.basis} lights`;
  });
  store.on("lighting", ({ frame }) => {
    if (frame.solveMs !== undefined) solve.textContent = `solve ${frame.solveMs.toFixed(0)} ms${frame.preview ? " (preview)" : ""}`;
  });
  store.on("state", (s) => { revision.textContent = `rev ${s.revision}`; });
  store.on("connection", ({ status }) => {
    conn.className = `conn ${status}`;
    conn.textContent = status === "open" ? "connected" : status;
  });
  queueMicrotask(() => { tool.textContent = hint(); });
  return h("footer", { class: "statusbar" }, tool, h("span", { class: "spacer" }), scene, solve, revision, conn);
}
