// The left tool strip and the top bar (project, undo/redo, exposure, backdrop, help).

import type { App } from "../app";
import type { ToolId } from "../keys";
import type { BackdropMode } from "../view/background";
import { button, h, icon, select, slider } from "./dom";
import { ICONS } from "./icons";

const TOOLS: { id: ToolId; label: string; key: string }[] = [
  { id: "diffuse", label: "Diffuse brush", key: "B" },
  { id: "specular", label: "Specular brush", key: "S" },
  { id: "eyedropper", label: "Eyedropper", key: "I" },
  { id: "rotate", label: "Rotate lighting", key: "R" },
  { id: "move", label: "Move stroke", key: "M" },
  { id: "light", label: "Place a light", key: "L" },
  { id: "orbit", label: "Orbit", key: "O" },
];

export function toolStrip(app: App): HTMLElement {
  const buttons = TOOLS.map((t) => {
    const b = h("button", {
      type: "button", class: "tool", "data-testid": `tool-${t.id}`, "data-tool": t.id,
      title: `${t.label} (${t.key})`, "aria-label": `${t.label} (${t.key})`, "aria-pressed": "false",
      onclick: () => app.store.setTool(t.id),
    }, icon(ICONS[t.id]), h("span", { class: "tool-key" }, t.key));
    return b;
  });
  const mark = (id: ToolId) => buttons.forEach((b) => {
    const on = b.dataset.tool === id;
    b.classList.toggle("active", on);
    b.setAttribute("aria-pressed", String(on));
  });
  app.store.on("tool", mark);
  mark(app.store.tool);
  return h("nav", { class: "toolstrip", "aria-label": "Tools", "data-testid": "toolbar" }, ...buttons);
}

export function topBar(app: App, openHelp: () => void): HTMLElement {
  const { store, conn } = app;
  const project = h("span", { class: "project-name", "data-testid": "project-name" }, "—");
  const undo = button(icon(ICONS.undo), "undo", () => conn.send({ type: "undo" }), { title: "Undo (Ctrl+Z)", "aria-label": "Undo", class: "icon-btn", disabled: true });
  const redo = button(icon(ICONS.redo), "redo", () => conn.send({ type: "redo" }), { title: "Redo (Ctrl+Shift+Z)", "aria-label": "Redo", class: "icon-btn", disabled: true });
  store.on("state", (s) => {
    undo.disabled = !s.canUndo;
    redo.disabled = !s.canRedo;
    project.textContent = s.project.name;
    project.title = s.project.folder;
  });
  const exposure = slider({
    testid: "exposure", name: "Exposure (stops)", min: -8, max: 8, step: 0.1, value: store.exposure, numberMin: -10, numberMax: 10, digits: 1,
    onInput: (v) => store.setExposure(v),
  });
  store.on("exposure", (v) => exposure.set(v));
  const backdrop = select("backdrop", [["env", "Environment"], ["grey", "Grey"], ["photo", "Photo"]], store.backdrop,
    (v) => store.setBackdrop(v as BackdropMode), "Backdrop");
  store.on("backdrop", (v) => { backdrop.value = v; });
  const help = button(icon(ICONS.help), "help-button", openHelp, { class: "icon-btn", title: "Shortcuts (?)", "aria-label": "Keyboard shortcuts" });
  return h("header", { class: "topbar" },
    h("div", { class: "brand" }, h("span", { class: "logo" }), "envpaint"),
    h("div", { class: "project" }, project),
    h("div", { class: "group" }, undo, redo),
    h("div", { class: "spacer" }),
    h("label", { class: "group compact" }, h("span", { class: "muted" }, "Exposure"), exposure.el, h("span", { class: "muted unit" }, "EV")),
    h("label", { class: "group compact" }, h("span", { class: "muted" }, "Backdrop"), backdrop),
    help,
  );
}
