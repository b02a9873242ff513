// Environment panel: the lat-long preview of the latest solve (Mitsuba layout, row 0 = up),
// tone-mapped as the view is (exposure, clip, sRGB); the rotation angles; the prior: a
// colour, or an HDRI to start from (uploaded as kind 'environment', then prior.image; kept at
// full resolution under the lights, envpaint/base), and the way back to a colour.

import type { App } from "../app";
import type { StateMessage, Vec3 } from "../protocol.gen";
import { colourWithIntensity, hexToSrgb, splitHdr, srgbToHex, toDisplay8, type RGB } from "../colour";
import { acceptOf, ENVIRONMENT, isOfType } from "../filetypes";
import { button, filePicker, h, row, select } from "./dom";
import { prefixed } from "./materials";

export type EnvPreset = "mitsuba" | "threejs" | "blender";
export const ENV_PRESETS: [EnvPreset, string][] = [
  ["mitsuba", "Mitsuba / glTF layout"], ["threejs", "three.js layout"], ["blender", "Blender layout"]];

/** What the prior row shows of the state: the HDRI's file name, or null for a colour. */
export function priorImageLabel(s: Pick<StateMessage, "priorImage">): string | null {
  return s.priorImage ? s.priorImage.path.replace(/^.*\//, "") : null;
}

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

  // ... or an HDRI to start from, in the layout chosen
  const preset = select("prior-image-preset", ENV_PRESETS, "mitsuba", (v) => {
    const image = store.state?.priorImage;
    if (image && image.preset !== v) sendImage(image.path, v as EnvPreset);
  }, "Layout of the HDRI");
  const sendImage = (path: string, p: EnvPreset) =>
    conn.request({ type: "prior.image", path, preset: p }).reply.catch(app.fail);
  const load = async (file: File) => {
    if (!isOfType(file.name, ENVIRONMENT)) {
      return app.messages.error(`${file.name}: not an HDRI to start from (${ENVIRONMENT.names}).`);
    }
    let path: string;
    try {
      path = await app.http.upload("environment", file);
    } catch (err) {
      return app.messages.error(prefixed(file.name, (err as Error).message));
    }
    try {
      await conn.request({ type: "prior.image", path, preset: preset.value as EnvPreset }).reply;
    } catch (err) {
      return app.fail(err); // the server's one line, naming the file, is shown already
    }
    app.messages.info(`${file.name} is the environment to start from (Ctrl+Z goes back).`);
  };
  const picker = filePicker("prior-image-file", acceptOf(ENVIRONMENT), (f) => void load(f), "HDRI to start from");
  const start = button("Start from HDRI…", "prior-image-start", () => picker.click(),
    { class: "btn small", title: `Start from an HDR environment map (${ENVIRONMENT.names}), kept at full resolution under what you paint` });
  const imageName = h("span", { class: "muted small", "data-testid": "prior-image" });
  const toColour = button("×", "prior-image-clear", () => sendPrior(), {
    class: "icon-btn small", title: "Back to a constant colour (the HDRI's mean)", "aria-label": "Back to a constant prior colour" });
  const showImage = (s: StateMessage) => {
    const name = priorImageLabel(s);
    imageName.textContent = name ?? "";
    imageName.title = s.priorImage?.path ?? "";
    toColour.hidden = name === null;
    if (s.priorImage) preset.value = s.priorImage.preset;
  };
  store.on("state", showImage);
  toColour.hidden = true;

  return h("div", { class: "stack" },
    h("div", { class: "env-frame" }, canvas),
    row("Rotation °", h("div", { class: "inline" }, ...angles, reset)),
    row("Prior", h("div", { class: "inline" }, priorHex, h("span", { class: "muted small" }, "×"), priorIntensity)),
    row("HDRI", h("div", { class: "inline" }, start, picker, imageName, toColour)),
    row("Layout", preset),
  );
}
