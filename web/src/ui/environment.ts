// Environment panel: the lat-long preview of the latest solve (Mitsuba layout, row 0 = up),
// tone-mapped as the view is (exposure, clip, sRGB); the rotation angles; the prior colour.

import type { App } from "../app";
import type { Vec3 } from "../protocol.gen";
import { colourWithIntensity, hexToSrgb, splitHdr, srgbToHex, toDisplay8, type RGB } from "../colour";
import { button, h, row } from "./dom";

/** Writes (h, w, 3) linear floats into RGBA8 display pixels after `exposure` stops. */
export function toneMap(env: ArrayLike<number>, width: number, height: number, exposure: number, out: Uint8ClampedArray): void {
  for (let p = 0; p < width * height; p++) {
    out[4 * p] = toDisplay8(env[3 * p], exposure);
    out[4 * p + 1] = toDisplay8(env[3 * p + 1], exposure);
    out[4 * p + 2] = toDisplay8(env[3 * p + 2], exposure);
    out[4 * p + 3] = 255;
  }
}

const DEG = 180 / Math.PI;

export function environmentPanel(app: App): HTMLElement {
  const { store, conn } = app;
  const canvas = h("canvas", { class: "env-preview", "data-testid": "env-preview", width: 128, height: 64, title: "Environment (lat-long, up at the top, +Z at the centre)" });
  const ctx = canvas.getContext("2d")!;
  const draw = () => {
    const env = store.lighting?.env;
    if (!env || env.shape.length !== 3) return;
    const [hgt, wid] = env.shape;
    if (canvas.width !== wid || canvas.height !== hgt) { canvas.width = wid; canvas.height = hgt; }
    const img = ctx.createImageData(wid, hgt);
    toneMap(env.data, wid, hgt, store.exposure, img.data);
    ctx.putImageData(img, 0, 0);
  };
  store.on("lighting", draw);
  store.on("exposure", draw);

  // rotation, shown in degrees, sent in radians
  const angles = ["x", "y", "z"].map((axis) =>
    h("input", { type: "number", class: "num", step: 1, "data-testid": `rotation-${axis}`, "aria-label": `Rotation about ${axis.toUpperCase()} (degrees)`, value: 0 }));
  const sendRotation = () => {
    const r = angles.map((a) => Number(a.value) / DEG);
    if (r.some((v) => !Number.isFinite(v))) return app.messages.error("Rotation: each angle must be a number of degrees.");
    conn.send({ type: "rotation.set", rotation: r as Vec3 });
  };
  angles.forEach((a) => a.addEventListener("change", sendRotation));
  const reset = button("⟲", "rotation-reset", () => conn.send({ type: "rotation.set", rotation: [0, 0, 0] }), { class: "icon-btn small", title: "Reset the rotation", "aria-label": "Reset the rotation" });
  const showRotation = (r: Vec3) => angles.forEach((a, k) => {
    if (document.activeElement !== a) a.value = String(Number((r[k] * DEG).toFixed(1)));
  });
  store.on("state", (s) => showRotation(s.rotation));
  store.on("lighting", ({ frame }) => showRotation(frame.rotation)); // live while dragging

  // prior: a constant environment of this linear colour
  const priorHex = h("input", { type: "color", class: "colour-input", "data-testid": "prior-colour", "aria-label": "Prior colour" });
  const priorIntensity = h("input", { type: "number", class: "num", min: 0, max: 64, step: "any", "data-testid": "prior-intensity", "aria-label": "Prior intensity" });
  const sendPrior = () => {
    const k = Number(priorIntensity.value);
    if (!Number.isFinite(k) || k < 0) return app.messages.error("Prior intensity must be a number >= 0.");
    conn.send({ type: "prior.set", color: colourWithIntensity(srgbToHex(hexToSrgb(priorHex.value)), k) });
  };
  priorHex.addEventListener("change", sendPrior);
  priorIntensity.addEventListener("change", sendPrior);
  store.on("state", (s) => {
    if (document.activeElement === priorHex || document.activeElement === priorIntensity) return;
    const { hex, intensity } = splitHdr(s.prior as RGB);
    priorHex.value = hex;
    priorIntensity.value = String(Number(intensity.toFixed(3)));
  });

  return h("div", { class: "stack" },
    h("div", { class: "env-frame" }, canvas),
    row("Rotation °", h("div", { class: "inline" }, ...angles, reset)),
    row("Prior", h("div", { class: "inline" }, priorHex, h("span", { class: "muted small" }, "×"), priorIntensity)),
  );
}
