// Files panel: save as / open projects, open the bundled example, export the environment map, PNG screenshot. (Kept
// versions are the Versions panel, ui/history.ts; the composite export is in the Photo panel.)

import type { App } from "../app";
import type { ProjectListing } from "../protocol.gen";
import { saveBlob } from "../net/http";
import { button, h, icon, row, select } from "./dom";
import { ICONS } from "./icons";

const NAME = /^[A-Za-z0-9][A-Za-z0-9 _.-]{0,99}$/;

export function exportQuery(format: string, width: number, preset: string): string {
  return `/api/export?format=${encodeURIComponent(format)}&width=${width}&preset=${encodeURIComponent(preset)}`;
}

/** "#12 · 13 Dec 21:05 · 4 strokes" */
export function versionLabel(v: { number: number; time: string; strokes: number }): string {
  const t = new Date(v.time);
  const when = Number.isNaN(t.getTime()) ? v.time : t.toLocaleString(undefined, { day: "numeric", month: "short", hour: "2-digit", minute: "2-digit" });
  return `#${v.number} · ${when} · ${v.strokes} stroke${v.strokes === 1 ? "" : "s"}`;
}

export function filesPanel(app: App): HTMLElement {
  const { conn, store, messages } = app;
  const name = h("input", { type: "text", class: "grow", placeholder: "project name", "data-testid": "save-name", "aria-label": "Project name", spellcheck: "false" });
  const save = button("Save as", "save-button", () => {
    const n = name.value.trim().replace(/\.json$/i, "");
    if (!NAME.test(n)) return messages.error(`Project name "${n}": use letters, digits, space, _ . - (starting with a letter or digit).`);
    conn.request({ type: "project.save", name: n }).reply.then(() => messages.info(`Saved as ${n}.json`), app.fail);
  });
  const list = h("select", { class: "grow", "data-testid": "project-list", "aria-label": "Projects" }, h("option", { value: "" }, "— refresh the list —"));
  const refresh = () => conn.request<ProjectListing>({ type: "project.list" }).reply.then((r) => {
    list.replaceChildren(...(r.projects.length ? r.projects.map((p) => h("option", { value: p }, p)) : [h("option", { value: "" }, "no projects")]));
  }, app.fail);
  const open = button("Open", "project-open", () => {
    const n = list.value.replace(/\.json$/i, "");
    if (!n) return messages.error("Choose a project to open (refresh the list first).");
    conn.request({ type: "project.open", name: n }).reply.then(() => messages.info(`Opened ${n}`), app.fail);
  });
  const example = button("Open example", "open-example", () => {
    conn.request({ type: "project.example" }).reply.then(() => messages.info("Opened the example (example.json)"), app.fail);
  }, { title: "Open a fresh copy of the bundled showcase as example.json (an earlier one is kept as a version)" });
  store.on("state", (s) => { if (document.activeElement !== name && !name.value) name.value = s.project.name.replace(/\.json$/i, ""); });
  store.on("connection", ({ status }) => { if (status === "open") void refresh(); });

  const format = select("export-format", [["exr", "OpenEXR (.exr)"], ["hdr", "Radiance (.hdr)"]], "exr", () => {}, "Export format");
  const width = select("export-width", [["1024", "1024 × 512"], ["2048", "2048 × 1024"], ["4096", "4096 × 2048"]], "2048", () => {}, "Export width");
  const preset = select("export-preset", [["mitsuba", "Mitsuba"], ["blender", "Blender"], ["threejs", "three.js"]], "mitsuba", () => {}, "Export preset");
  const exportButton = button(h("span", { class: "inline" }, icon(ICONS.download), "Export environment"), "export-button", async () => {
    exportButton.disabled = true;
    try {
      const fallback = `environment-${preset.value}-${width.value}.${format.value}`;
      const { blob, name: file } = await app.http.download(exportQuery(format.value, Number(width.value), preset.value), fallback);
      saveBlob(blob, file);
      messages.info(`Exported ${file}`);
    } catch (e) {
      messages.error((e as Error).message);
    } finally {
      exportButton.disabled = false;
    }
  }, { class: "btn primary" });
  const shot = button(h("span", { class: "inline" }, icon(ICONS.camera), "Screenshot PNG"), "screenshot-button", async () => {
    try {
      saveBlob(await app.view.screenshot(), `${(store.state?.project.name ?? "envpaint").replace(/\.json$/i, "")}-view.png`);
    } catch (e) {
      messages.error((e as Error).message);
    }
  });

  return h("div", { class: "stack" },
    h("div", { class: "inline" }, name, save),
    h("div", { class: "inline" }, list, button("↻", "project-refresh", () => void refresh(), { class: "icon-btn", title: "Refresh the list", "aria-label": "Refresh the project list" }), open),
    h("div", { class: "inline end" }, example),
    h("hr"),
    row("Format", format), row("Width", width), row("Layout", preset),
    h("div", { class: "inline end" }, shot, exportButton),
  );
}
