// Placed lights on the page: the Lights panel (the light tool's method and shape, the
// presets, the map canvas) and a light's row in the Strokes list (name, match, hide, delete,
// colour, intensity, shape; the selected light's size, aspect, rotation, softness and intensity; each
// change one light.update, one undo step, the row redrawn from the state that answers it).

import type { App } from "../app";
import type { LightMethod, LightPreset, LightShape, LightState, LightUpdate } from "../protocol.gen";
import { colourWithIntensity, splitHdr, type RGB } from "../colour";
import { presetMessage } from "../tools/light";
import { h, icon, row, select } from "./dom";
import { ICONS } from "./icons";
import type { MapCanvas } from "./mapCanvas";

const DEG = 180 / Math.PI;

export const METHODS: [LightMethod, string][] = [
  ["reflection", "Reflection"], ["illumination", "Illumination"], ["rim", "Rim"]];
export const SHAPES: [LightShape, string][] = [["rectangle", "Rectangle"], ["strip", "Strip"], ["disc", "Disc"]];
export const PRESETS: [LightPreset, string][] = [
  ["three-point", "Three-point studio"], ["product-strip", "Product-shot strips"], ["soft-overhead", "Soft overhead"]];

export function lightsPanel(app: App, map: MapCanvas): HTMLElement {
  const { store, conn, view } = app;
  const method = select("light-tool-method", METHODS, store.lightTool.method,
    (v) => store.setLightTool({ method: v as LightMethod }), "How a click places the light");
  const shape = select("light-tool-shape", SHAPES, store.lightTool.shape,
    (v) => store.setLightTool({ shape: v as LightShape }), "Shape of a new light");
  store.on("lightTool", (s) => { method.value = s.method; shape.value = s.shape; });
  const replace = h("input", { type: "checkbox", "data-testid": "light-preset-replace", "aria-label": "Replace the lights" });
  const preset = select("light-preset", [["", "Preset…"], ...PRESETS], "", (v) => {
    preset.value = "";
    if (!v) return;
    conn.request({ ...presetMessage(v as LightPreset, view.eye, view.target), replace: replace.checked }).reply.catch(app.fail);
  }, "Add a preset set of lights, placed from this view");
  return h("div", { class: "stack" },
    row("Place by", h("div", { class: "inline" }, method, shape)),
    row("Presets", h("div", { class: "inline" }, preset,
      h("label", { class: "preset-replace muted small", title: "The preset replaces the lights placed so far" }, replace, "replace"))),
    h("div", { class: "env-frame" }, map.el),
    h("p", { class: "muted small" }, "L, then click the model: the light goes where the point reflects (Reflection), faces (Illumination) or behind it (Rim). Drag the selected light on the model or on the map to move it; click a stroke's region on the map to select the stroke."),
  );
}

/** The light.update for one changed field of a row, or null when the value is not valid. */
export function fieldUpdate(l: LightState, field: "size" | "aspect" | "rotation" | "softness" | "intensity", text: string): Omit<LightUpdate, "seq"> | null {
  const v = Number(text);
  if (text.trim() === "" || !Number.isFinite(v)) return null;
  const value = field === "size" || field === "rotation" || field === "softness" ? v / DEG : v;
  if ((field === "size" || field === "aspect") && !(value > 0)) return null;
  if ((field === "softness" || field === "intensity") && value < 0) return null;
  return { type: "light.update", id: l.id, [field]: value };
}

/** The row's match toggle: matched (the solve finds its colour x intensity) or fixed again. */
export function matchToggle(l: LightState): Omit<LightUpdate, "seq"> {
  return { type: "light.update", id: l.id, match: !l.match };
}

/** The value a row's field shows (degrees for angles). */
export function fieldText(l: LightState, field: "size" | "aspect" | "rotation" | "softness" | "intensity"): string {
  const v = l[field];
  return String(Number((field === "size" || field === "rotation" || field === "softness" ? v * DEG : v).toFixed(field === "aspect" ? 3 : 2)));
}

const FIELDS: { field: "size" | "aspect" | "rotation" | "softness" | "intensity"; label: string; title: string; step: number; min?: number }[] = [
  { field: "size", label: "W°", title: "Width, degrees", step: 1, min: 0.01 },
  { field: "aspect", label: "H/W", title: "Aspect: height / width", step: 0.05, min: 0.001 },
  { field: "rotation", label: "⟳°", title: "Rotation about its centre, degrees", step: 5 },
  { field: "softness", label: "soft°", title: "Edge softness (90 → 10 % width), degrees", step: 0.5, min: 0 },
  { field: "intensity", label: "×", title: "Intensity (times the colour)", step: 0.5, min: 0 },
];

/** A light's row in the Strokes list. */
export function lightRow(app: App, l: LightState): HTMLElement {
  const { store, conn } = app;
  const selected = store.selected === l.id;
  const send = (msg: Omit<LightUpdate, "seq"> | null) => { if (msg) conn.request(msg).reply.catch(app.fail); };
  const stop = (fn: (e: Event) => void) => (e: Event) => { e.stopPropagation(); fn(e); };
  const li = h("li", {
    class: "stroke-row light-row" + (selected ? " selected" : "") + (l.hidden ? " hidden-stroke" : ""),
    "data-testid": "light-row", "data-light-id": l.id, role: "option", "aria-selected": String(selected), "aria-label": l.name,
    onclick: () => store.select(selected ? null : l.id),
  });
  const { hex } = splitHdr(l.colour as RGB);
  const colour = h("input", {
    type: "color", class: "swatch", "data-testid": "light-colour", value: hex, "aria-label": `Colour of ${l.name}`,
    title: "The light's colour (its intensity multiplies it)", onclick: stop(() => undefined),
    onchange: stop((e) => send({ type: "light.update", id: l.id, colour: colourWithIntensity((e.target as HTMLInputElement).value, 1) })),
  });
  const name = h("input", {
    type: "text", class: "stroke-name", "data-testid": "light-name", value: l.name, maxlength: 200,
    "aria-label": "Light name", title: "Rename (Enter)", onclick: stop(() => undefined),
    onkeydown: (e: Event) => {
      const k = (e as KeyboardEvent).key, input = e.target as HTMLInputElement;
      if (k === "Enter") input.blur();
      if (k === "Escape") { input.value = l.name; input.blur(); }
    },
    onchange: stop((e) => {
      const input = e.target as HTMLInputElement, value = input.value.trim();
      if (value && value !== l.name) send({ type: "light.update", id: l.id, name: value });
      else input.value = l.name;
    }),
  });
  const shape = h("select", {
    class: "light-shape", "data-testid": "light-shape", "aria-label": `Shape of ${l.name}`, onclick: stop(() => undefined),
    onchange: stop((e) => send({ type: "light.update", id: l.id, shape: (e.target as HTMLSelectElement).value as LightShape })),
  }, ...SHAPES.map(([v, label]) => h("option", { value: v }, label)));
  shape.value = l.shape;
  const vis = h("button", {
    type: "button", class: "icon-btn small", "data-testid": "light-visibility", "aria-pressed": String(!l.hidden),
    title: l.hidden ? "Show (H)" : "Hide (H)", "aria-label": l.hidden ? "Show light" : "Hide light",
    onclick: stop(() => send({ type: "light.update", id: l.id, hidden: !l.hidden })),
  }, icon(l.hidden ? ICONS.eyeOff : ICONS.eye));
  // "match this colour": the solve finds the light's colour x intensity (the strokes decide)
  const match = h("button", {
    type: "button", class: "icon-btn small light-match" + (l.match ? " on" : ""), "data-testid": "light-match",
    "aria-pressed": String(l.match), "aria-label": l.match ? "Fix the light's intensity" : "Match this colour",
    title: l.match ? "Matched: the strokes set its colour and intensity (click to fix it as it is)"
      : "Match this colour: let the strokes set the light's colour and intensity",
    onclick: stop(() => send(matchToggle(l))),
  }, "≈");
  const del = h("button", {
    type: "button", class: "icon-btn small danger", "data-testid": "light-delete", title: "Delete (Del)", "aria-label": "Delete light",
    onclick: stop(() => conn.request({ type: "light.remove", id: l.id }).reply.catch(app.fail)),
  }, icon(ICONS.trash));
  const fields = FIELDS.map(({ field, label, title, step, min }) => {
    const input = h("input", {
      type: "number", class: "num light-field", "data-testid": `light-${field}`, value: fieldText(l, field), step, min,
      title, "aria-label": `${title} of ${l.name}`, onclick: stop(() => undefined),
      onchange: stop((e) => {
        const target = e.target as HTMLInputElement, msg = fieldUpdate(l, field, target.value);
        if (msg) send(msg);
        else target.value = fieldText(l, field);
      }),
    });
    return h("label", { class: "light-param small", title }, h("span", { class: "muted" }, label), input);
  });
  li.append(...[
    h("div", { class: "stroke-line" }, h("span", { class: "chip light", title: "A placed light" }, icon(ICONS.light)), colour, name, shape, match, vis, del),
    // the shape's numbers for the selected light only: a preset's three lights stay short
    selected ? h("div", { class: "stroke-line tools light-params" }, ...fields) : null,
  ].filter((el): el is HTMLDivElement => el !== null));
  return li;
}
