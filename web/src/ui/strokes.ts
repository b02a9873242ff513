// The stroke list: one row per stroke of the latest state. Edits go to the server as
// stroke.update / stroke.remove; the list redraws from the state that answers them.

import type { App } from "../app";
import type { StrokeChanges, StrokeState } from "../protocol.gen";
import { cssColour, splitHdr, type RGB } from "../colour";
import { h, icon } from "./dom";
import { ICONS } from "./icons";

export function strokesPanel(app: App): HTMLElement {
  const { store, conn } = app;
  const list = h("ul", { class: "stroke-list", "data-testid": "stroke-list", role: "listbox", "aria-label": "Strokes" });
  const empty = h("p", { class: "muted small empty", "data-testid": "stroke-empty" }, "No strokes yet. Pick a brush (B or S) and paint on the model.");

  const update = (s: StrokeState, changes: StrokeChanges) => conn.send({ type: "stroke.update", id: s.id, changes });

  const rowFor = (s: StrokeState, index: number): HTMLElement => {
    const { intensity } = splitHdr(s.color as RGB);
    const li = h("li", {
      class: "stroke-row" + (store.selected === s.id ? " selected" : "") + (s.hidden ? " hidden-stroke" : ""),
      "data-testid": "stroke-row", "data-stroke-id": s.id, role: "option", "aria-selected": String(store.selected === s.id),
      onclick: () => store.select(store.selected === s.id ? null : s.id),
    });
    const stop = (fn: () => void) => (e: Event) => { e.stopPropagation(); fn(); };
    const recolour = h("button", {
      type: "button", class: "swatch", "data-testid": "stroke-recolour", style: `background:${cssColour(s.color as RGB)}`,
      title: "Click: paint this stroke with the current colour", "aria-label": "Recolour with the current colour",
      onclick: stop(() => update(s, { color: store.colour })),
    });
    const pick = h("button", {
      type: "button", class: "icon-btn small", "data-testid": "stroke-pick", title: "Use this stroke's colour for the brush", "aria-label": "Use this stroke's colour",
      onclick: stop(() => store.setBrush(splitHdr(s.color as RGB))),
    }, icon(ICONS.eyedropper));
    const brush = h("button", {
      type: "button", class: "chip " + s.brush, "data-testid": "stroke-brush", title: "Toggle diffuse / specular",
      onclick: stop(() => update(s, { brush: s.brush === "diffuse" ? "specular" : "diffuse" })),
    }, s.brush === "diffuse" ? "Diffuse" : "Specular");
    const vis = h("button", {
      type: "button", class: "icon-btn small", "data-testid": "stroke-visibility", "aria-pressed": String(!s.hidden),
      title: s.hidden ? "Show (H)" : "Hide (H)", "aria-label": s.hidden ? "Show stroke" : "Hide stroke",
      onclick: stop(() => update(s, { hidden: !s.hidden })),
    }, icon(s.hidden ? ICONS.eyeOff : ICONS.eye));
    const del = h("button", {
      type: "button", class: "icon-btn small danger", "data-testid": "stroke-delete", title: "Delete (Del)", "aria-label": "Delete stroke",
      onclick: stop(() => conn.send({ type: "stroke.remove", id: s.id })),
    }, icon(ICONS.trash));
    li.append(
      recolour,
      h("span", { class: "stroke-name" }, `${index + 1}`, h("span", { class: "muted small" }, intensity > 1 ? ` ×${intensity.toFixed(1)}` : "")),
      brush, h("span", { class: "spacer" }), pick, vis, del,
    );
    return li;
  };

  const render = () => {
    const strokes = store.state?.strokes ?? [];
    if (store.selected && !strokes.some((s) => s.id === store.selected)) store.select(null);
    list.replaceChildren(...strokes.map(rowFor));
    empty.hidden = strokes.length > 0;
  };
  store.on("state", render);
  store.on("selection", render);
  return h("div", { class: "stack" }, list, empty);
}

/** Toggles the selected stroke's visibility (the H key). */
export function toggleSelectedHidden(app: App): void {
  const s = app.store.stroke(app.store.selected);
  if (s) app.conn.send({ type: "stroke.update", id: s.id, changes: { hidden: !s.hidden } });
}

/** Deletes the selected stroke (the Delete key). */
export function deleteSelected(app: App): void {
  const s = app.store.stroke(app.store.selected);
  if (s) app.conn.send({ type: "stroke.remove", id: s.id });
}
