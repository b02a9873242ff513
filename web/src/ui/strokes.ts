// The stroke list: one row per stroke of the latest state. A row shows the target colour
// (click: a colour picker) next to the colour the lights reach and the percentage reached;
// a missed stroke's row opens to say why. Name, strength, lock, brush and visibility are
// edited in place. Edits go to the server as stroke.update / stroke.remove / orphans.remove
// (each one undo step); the list redraws from the state that answers them. A row shows the
// stroke selected or hovered on the map canvas (its region there).

import type { App } from "../app";
import type { StrokeChanges, StrokeState } from "../protocol.gen";
import { colourWithIntensity, cssColour, splitHdr, type RGB } from "../colour";
import { h, icon } from "./dom";
import { ICONS } from "./icons";
import { lightRow } from "./lights";
import { reachedLabel, reasons } from "./strokeReport";

export function strokesPanel(app: App): HTMLElement {
  const { store, conn } = app;
  const list = h("ul", { class: "stroke-list", "data-testid": "stroke-list", role: "listbox", "aria-label": "Strokes" });
  const empty = h("p", { class: "muted small empty", "data-testid": "stroke-empty" }, "No strokes or lights yet. Pick a brush (B or S) and paint on the model, or place a light (L).");
  const orphans = h("button", {
    type: "button", class: "btn small danger", "data-testid": "remove-orphaned", hidden: true,
    title: "Remove every stroke the mesh change left off the surface (undoable)",
    onclick: () => conn.send({ type: "orphans.remove" }),
  });

  const update = (s: StrokeState, changes: StrokeChanges) => conn.send({ type: "stroke.update", id: s.id, changes });
  const stop = (fn: (e: Event) => void) => (e: Event) => { e.stopPropagation(); fn(e); };

  const rowFor = (s: StrokeState, names: Map<string, string>): HTMLElement => {
    const { hex, intensity } = splitHdr(s.color as RGB);
    const a = s.attainment;
    const li = h("li", {
      class: "stroke-row" + (store.selected === s.id ? " selected" : "") + (s.hidden ? " hidden-stroke" : "")
        + (s.orphaned ? " orphaned" : "") + (a.status === "missed" ? " missed" : ""),
      "data-testid": "stroke-row", "data-stroke-id": s.id, "data-status": a.status, role: "option",
      "aria-selected": String(store.selected === s.id), "aria-label": s.name,
      onclick: () => store.select(store.selected === s.id ? null : s.id),
    });
    // the target: a colour picker of the sRGB colour, its HDR intensity kept
    const picker = h("input", {
      type: "color", class: "swatch", "data-testid": "stroke-colour", value: hex,
      title: `Target ${fmt(s.color)}: click to pick another colour`, "aria-label": `Colour of ${s.name}`,
      onclick: stop(() => undefined),
      onchange: stop((e) => update(s, { color: colourWithIntensity((e.target as HTMLInputElement).value, intensity) })),
    });
    const achieved = h("span", {
      class: "swatch achieved" + (a.achieved ? "" : " none"), "data-testid": "stroke-achieved",
      style: a.achieved ? `background:${cssColour(a.achieved as RGB)}` : undefined,
      title: a.achieved ? `Reached ${fmt(a.achieved)}` : "Not solved", role: "img",
      "aria-label": a.achieved ? `Reached colour ${fmt(a.achieved)}` : "Not solved",
    });
    const reached = h("span", { class: "reached small" + (a.status === "missed" ? " warn" : ""), "data-testid": "stroke-reached" }, reachedLabel(s));
    const name = h("input", {
      type: "text", class: "stroke-name", "data-testid": "stroke-name", value: s.name, maxlength: 200,
      "aria-label": "Stroke name", title: "Rename (Enter)", onclick: stop(() => undefined),
      onkeydown: (e: Event) => {
        const k = (e as KeyboardEvent).key;
        if (k === "Enter") (e.target as HTMLInputElement).blur();
        if (k === "Escape") { (e.target as HTMLInputElement).value = s.name; (e.target as HTMLInputElement).blur(); }
      },
      onchange: stop((e) => {
        const value = (e.target as HTMLInputElement).value.trim();
        if (value && value !== s.name) update(s, { name: value });
        else (e.target as HTMLInputElement).value = s.name;
      }),
    });
    const strength = h("input", {
      type: "number", class: "strength", "data-testid": "stroke-strength", value: s.strength, min: 0.1, max: 100, step: 0.5,
      title: "Strength: how hard the stroke pulls towards its colour (1: the default)", "aria-label": `Strength of ${s.name}`,
      onclick: stop(() => undefined),
      onchange: stop((e) => {
        const v = Number((e.target as HTMLInputElement).value);
        if (Number.isFinite(v) && v > 0 && v <= 100 && v !== s.strength) update(s, { strength: v });
        else (e.target as HTMLInputElement).value = String(s.strength);
      }),
    });
    const lock = h("button", {
      type: "button", class: "chip lock" + (s.locked ? " on" : ""), "data-testid": "stroke-lock", "aria-pressed": String(s.locked),
      title: s.locked ? "Locked: met wherever the others allow. Click to unlock" : "Lock: meet this stroke first, solve the rest around it",
      onclick: stop(() => update(s, { locked: !s.locked })),
    }, s.locked ? "Locked" : "Lock");
    const brushColour = h("button", {
      type: "button", class: "icon-btn small", "data-testid": "stroke-recolour", title: "Paint this stroke with the brush colour",
      "aria-label": "Recolour with the brush colour", onclick: stop(() => update(s, { color: store.colour })),
    }, icon(ICONS.diffuse));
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
    const badge = s.orphaned ? h("span", { class: "badge danger", "data-testid": "stroke-orphaned", title: "Left off the surface by a mesh change: not solved" }, "orphaned") : null;
    const why = reasons(s, names);
    const details = why.length
      ? h("details", { class: "stroke-why small", "data-testid": "stroke-why", onclick: stop(() => undefined) },
        h("summary", {}, s.orphaned ? "Why not solved" : "Why it misses"), h("ul", {}, ...why.map((line) => h("li", {}, line))))
      : null;
    li.append(
      h("div", { class: "stroke-line" }, picker, achieved, name, reached, badge),
      h("div", { class: "stroke-line tools" }, brush, strength, lock, h("span", { class: "spacer" }),
        intensity > 1 ? h("span", { class: "muted small" }, `×${intensity.toFixed(1)}`) : null, brushColour, pick, vis, del),
      details ?? "",
    );
    return li;
  };

  let hovered: string | null = null;
  const markHovered = () => {
    for (const row of list.querySelectorAll<HTMLElement>(".stroke-row")) row.classList.toggle("map-hover", row.dataset.strokeId === hovered);
  };

  const render = () => {
    // a rename being typed survives a redraw of the list
    const active = document.activeElement;
    const typing = active instanceof HTMLInputElement && active.type === "text" && list.contains(active);
    const strokes = store.state?.strokes ?? [];
    const lights = store.state?.lights ?? [];
    if (store.selected && !strokes.some((s) => s.id === store.selected) && !lights.some((l) => l.id === store.selected)) store.select(null);
    const names = new Map(strokes.map((s) => [s.id, s.name]));
    if (typing) return;
    list.replaceChildren(...strokes.map((s) => rowFor(s, names)), ...lights.map((l) => lightRow(app, l)));
    markHovered();
    empty.hidden = strokes.length + lights.length > 0;
    const orphaned = strokes.filter((s) => s.orphaned).length;
    orphans.hidden = orphaned === 0;
    orphans.textContent = `Remove all orphaned (${orphaned})`;
  };
  store.on("state", render);
  store.on("selection", () => {
    render();
    // a stroke or light picked on the map canvas: its row comes into sight
    list.querySelector<HTMLElement>(".stroke-row.selected")?.scrollIntoView?.({ block: "nearest" });
  });
  // the stroke whose region the pointer is over on the map canvas
  store.on("mapHover", (id) => { hovered = id; markHovered(); });
  return h("div", { class: "stack" }, orphans, list, empty);
}

function fmt(rgb: readonly number[]): string {
  return rgb.map((c) => c.toFixed(3)).join(" ");
}

/** Toggles the selected stroke's or light's visibility (the H key). */
export function toggleSelectedHidden(app: App): void {
  const s = app.store.stroke(app.store.selected), l = app.store.light(app.store.selected);
  if (s) app.conn.send({ type: "stroke.update", id: s.id, changes: { hidden: !s.hidden } });
  else if (l) app.conn.send({ type: "light.update", id: l.id, hidden: !l.hidden });
}

/** Deletes the selected stroke or light (the Delete key). */
export function deleteSelected(app: App): void {
  const s = app.store.stroke(app.store.selected), l = app.store.light(app.store.selected);
  if (s) app.conn.send({ type: "stroke.remove", id: s.id });
  else if (l) app.conn.send({ type: "light.remove", id: l.id });
}
