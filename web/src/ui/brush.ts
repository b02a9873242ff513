// Brush panel: colour (sRGB hex, stored linear), HDR intensity (log slider), screen radius.

import type { App } from "../app";
import { hexToSrgb, srgbToHex } from "../colour";
import { RADIUS_PX_MAX, RADIUS_PX_MIN } from "../tools/brushMath";
import { h, row, slider } from "./dom";

export const INTENSITY_MAX = 64;

export function brushPanel(app: App): HTMLElement {
  const { store } = app;
  const picker = h("input", { type: "color", class: "colour-input", "data-testid": "colour-picker", "aria-label": "Brush colour", value: store.brush.hex });
  const hex = h("input", { type: "text", class: "hex", "data-testid": "colour-hex", "aria-label": "Brush colour hex", spellcheck: "false", maxlength: 7, value: store.brush.hex });
  const swatch = h("div", { class: "swatch big", "data-testid": "colour-swatch", title: "Brush colour (linear x intensity)" });
  const linear = h("div", { class: "muted mono small", "data-testid": "colour-linear" });
  picker.addEventListener("input", () => store.setBrush({ hex: picker.value }));
  hex.addEventListener("change", () => {
    try {
      store.setBrush({ hex: srgbToHex(hexToSrgb(hex.value)) });
    } catch (err) {
      app.messages.error((err as Error).message);
      hex.value = store.brush.hex;
    }
  });
  const intensity = slider({
    testid: "intensity", name: "Intensity", min: -4, max: Math.log2(INTENSITY_MAX), step: 0.01, value: store.brush.intensity,
    numberMin: 0, numberMax: INTENSITY_MAX, digits: 3,
    toSlider: (v) => Math.log2(Math.max(v, 1 / 16)), fromSlider: (s) => Math.pow(2, s),
    onInput: (v) => store.setBrush({ intensity: v }),
  });
  const radius = slider({
    testid: "radius", name: "Brush radius (px)", min: RADIUS_PX_MIN, max: RADIUS_PX_MAX, step: 1, value: store.brush.radiusPx,
    numberMin: RADIUS_PX_MIN, numberMax: RADIUS_PX_MAX, digits: 0,
    onInput: (v) => store.setBrush({ radiusPx: Math.round(v) }),
  });
  const sync = () => {
    const b = store.brush;
    picker.value = b.hex;
    if (document.activeElement !== hex) hex.value = b.hex;
    intensity.set(b.intensity);
    radius.set(b.radiusPx);
    swatch.style.background = b.hex;
    swatch.dataset.intensity = `×${Number(b.intensity.toFixed(2))}`;
    linear.textContent = "linear " + store.colour.map((c) => c.toFixed(3)).join("  ");
  };
  store.on("brush", sync);
  sync();
  return h("div", { class: "stack" },
    h("div", { class: "colour-row" }, swatch, h("div", { class: "stack tight" }, h("div", { class: "inline" }, picker, hex), linear)),
    row("Intensity", intensity.el),
    row("Radius px", radius.el),
  );
}
