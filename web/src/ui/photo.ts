// Photo panel: the background plate of a composite (docs/compositing.md). Loading a photo
// uploads it (kind=plate), makes it the project's plate (composite.set) and shows it behind the
// model at its own aspect, seen through the camera matched to it. The controls edit the
// project's composite settings; the thumbnail is an eyedropper on the plate (plate.pick);
// "Export composite" downloads what `envpaint composite` renders.

import type { App } from "../app";
import type { CompositeSettings, CompositeState, ServerMessage } from "../protocol.gen";
import { linearToHex, type RGB } from "../colour";
import { acceptOf, isOfType, PLATE } from "../filetypes";
import { saveBlob } from "../net/http";
import { applyPicked } from "../tools/eyedropper";
import { viewPitch } from "../view/plateCamera";
import { button, filePicker, h, icon, row, select } from "./dom";
import { ICONS } from "./icons";
import { prefixed } from "./materials";

const THUMB_WIDTH = 256;

/** The plate pixel (column, row; pixel i centred at i) under a point at fractions (fx, fy) of the plate. */
export function pixelAtFraction(fx: number, fy: number, width: number, height: number): { x: number; y: number } {
  const clamp = (v: number, n: number) => Math.min(n - 1, Math.max(0, v));
  return { x: clamp(Math.round(fx * width - 0.5), width), y: clamp(Math.round(fy * height - 0.5), height) };
}

/** The settings after one change; a tilt replaces a horizon (the two may not both be given). */
export function changedSettings(base: CompositeSettings, change: Partial<CompositeSettings>): CompositeSettings {
  const next: CompositeSettings = { ...base, ...change };
  if (change.tilt !== undefined) delete next.horizon;
  if (change.horizon !== undefined) delete next.tilt;
  return next;
}

/** What identifies the shown plate: its path and true size (a new upload of another size differs). */
export function plateKey(c: CompositeState | null | undefined): string {
  return c ? `${c.settings.plate}|${c.width}x${c.height}` : "";
}

/** The composite's download: at the photo's own exposure, whatever the view's (docs/compositing.md). */
export function compositeQuery(format: string): string {
  return `/api/composite?format=${encodeURIComponent(format)}`;
}

export function isPlateFile(name: string): boolean {
  return isOfType(name, PLATE);
}

/** plate.pick requests waiting for their plate.colour (answered over the socket by seq). */
export class PlatePicks {
  private pending = new Map<number, { resolve(c: RGB): void; reject(e: Error): void }>();

  constructor(private readonly app: App) {}

  pick(x: number, y: number, radius: number): Promise<RGB> {
    const seq = this.app.conn.send({ type: "plate.pick", x, y, radius });
    if (seq < 0) return Promise.reject(new Error("Not connected to the envpaint engine; try again once it reconnects."));
    return new Promise((resolve, reject) => this.pending.set(seq, { resolve, reject }));
  }

  /** Every server message passes here (main.ts); the server's error text is shown by the session. */
  receive(msg: ServerMessage): void {
    const seq = (msg as { seq?: number }).seq;
    const p = seq === undefined ? undefined : this.pending.get(seq);
    if (!p) return;
    if (msg.type === "plate.colour") { this.pending.delete(seq!); p.resolve([...msg.color] as RGB); }
    else if (msg.type === "error") { this.pending.delete(seq!); p.reject(new Error(msg.message)); }
  }
}

export interface PhotoPanel {
  el: HTMLElement;
  load(file: File): Promise<void>;
  /** The eyedropper on the plate: picks around plate pixel (x, y) with the panel's radius, shows it. */
  pick(x: number, y: number): Promise<RGB>;
}

export function photoPanel(app: App, picks: PlatePicks): PhotoPanel {
  const { store, conn, messages } = app;
  const composite = () => store.state?.composite ?? null;

  // ---- the plate: thumbnail, and the full image handed to the view
  const thumb = h("canvas", { class: "plate-thumb", "data-testid": "plate-thumbnail", hidden: true, title: "Click to pick a colour from the photo" });
  const hint = h("p", { class: "muted small", "data-testid": "plate-empty" }, "Load a photo (PNG, JPEG, EXR, HDR) to put the model in it: it is shown behind the model, seen through a camera matched to it, and colours can be picked from it.");
  const info = h("span", { class: "muted small", "data-testid": "plate-info" });
  let wanted = "";      // plateKey of the plate shown, or being fetched
  let fetching = 0;     // generation: a later plate wins over an earlier fetch

  const showPlate = async (c: CompositeState | null, force = false) => {
    const key = plateKey(c);
    if (key === wanted && !force) return;
    wanted = key;
    const generation = ++fetching;
    if (!c) {
      app.view.plate.setImage(null);
      thumb.hidden = true;
      hint.hidden = false;
      info.textContent = "";
      if (store.backdrop === "photo") store.setBackdrop("env");
      return;
    }
    let bitmap: ImageBitmap;
    try {
      const { blob } = await app.http.download("/api/plate", "plate.png");
      bitmap = await createImageBitmap(blob, { colorSpaceConversion: "none" });
    } catch (err) {
      if (generation === fetching) messages.error(prefixed(c.settings.plate, `the photo could not be shown: ${(err as Error).message}`));
      return;
    }
    if (generation !== fetching) { bitmap.close(); return; }
    const full = h("canvas", { width: bitmap.width, height: bitmap.height });
    full.getContext("2d")!.drawImage(bitmap, 0, 0);
    thumb.width = Math.min(THUMB_WIDTH, bitmap.width);
    thumb.height = Math.max(1, Math.round(thumb.width * bitmap.height / bitmap.width));
    thumb.getContext("2d")!.drawImage(bitmap, 0, 0, thumb.width, thumb.height);
    bitmap.close();
    app.view.plate.setImage(full);
    thumb.hidden = false;
    hint.hidden = true;
    info.textContent = `${c.settings.plate.replace(/^.*\//, "")} · ${c.width} × ${c.height}`;
    // a new photo is shown; a reload or another tab keeps the backdrop the project saved
    const saved = store.state?.view?.backdrop;
    if (force || saved === undefined || saved === "photo") store.setBackdrop("photo");
  };

  // ---- loading a photo
  const load = async (file: File) => {
    if (!isPlateFile(file.name)) {
      return messages.error(`${file.name}: not a photo the designer can use as a plate (PNG, JPEG, EXR or HDR).`);
    }
    let path: string;
    try {
      path = await app.http.upload("plate", file);
    } catch (err) {
      return messages.error(prefixed(file.name, (err as Error).message));
    }
    const base = composite()?.settings;
    const settings: CompositeSettings = base ? { ...base, plate: path } : { plate: path, shadow_catcher: shadow.checked };
    try {
      await conn.request({ type: "composite.set", composite: settings }).reply;
    } catch (err) {
      return app.fail(err); // the server's error (naming the file) is in the message area already
    }
    messages.info(`${file.name} is the background plate.`);
    await showPlate(composite(), true);
  };
  const picker = filePicker("plate-file", acceptOf(PLATE), (f) => void load(f), "Background photo file");

  // ---- settings bound to state.composite.settings; each change sends composite.set
  const send = (change: Partial<CompositeSettings> | null) => {
    const c = composite();
    if (!c) return;
    conn.request({ type: "composite.set", composite: change === null ? null : changedSettings(c.settings, change) }).reply.catch(app.fail);
  };
  const numberInput = (testid: string, label: string, min: number, max: number, step: number) =>
    h("input", { type: "number", class: "num", min, max, step, "data-testid": testid, "aria-label": label, disabled: true });
  const fov = numberInput("plate-fov", "Vertical field of view of the photo (degrees)", 1, 179, 0.5);
  const tilt = numberInput("plate-tilt", "Camera tilt (degrees below the horizontal)", -89, 89, 0.5);
  const shadow = h("input", { type: "checkbox", "data-testid": "plate-shadow", "aria-label": "Shadow catcher", checked: true, disabled: true });
  const radius = numberInput("plate-radius", "Eyedropper radius on the photo (pixels)", 0, 50, 1);
  radius.disabled = false;
  radius.value = "2";
  const lock = h("input", { type: "checkbox", "data-testid": "plate-lock", "aria-label": "Lock the camera" });
  const remove = button("Remove photo", "plate-remove", () => send(null), { disabled: true });

  const numberChange = (input: HTMLInputElement, lo: number, hi: number, apply: (v: number) => void) =>
    input.addEventListener("change", () => {
      const v = Number(input.value);
      if (input.value.trim() === "" || !Number.isFinite(v) || v < lo || v > hi) {
        messages.error(`${input.getAttribute("aria-label")}: enter a number from ${lo} to ${hi}.`);
        return render();
      }
      apply(v);
    });
  numberChange(fov, 1, 179, (v) => send({ fov_y: v }));
  numberChange(tilt, -89, 89, (v) => send({ tilt: v }));
  numberChange(radius, 0, 50, () => {});
  shadow.addEventListener("change", () => send({ shadow_catcher: shadow.checked }));
  lock.addEventListener("change", () => store.setCameraLocked(lock.checked));
  store.on("cameraLocked", (locked) => { lock.checked = locked; });

  // ---- export
  const format = select("composite-format", [["zip", "PNG + EXR + environment (.zip)"], ["png", "PNG (sRGB, 8-bit)"], ["exr", "EXR (linear)"]], "zip", () => {}, "Composite format");
  const exportButton = button(h("span", { class: "inline" }, icon(ICONS.download), "Export composite"), "composite-export", async () => {
    exportButton.disabled = true;
    try {
      const project = (store.state?.project.name ?? "envpaint").replace(/\.json$/i, "");
      const { blob, name } = await app.http.download(compositeQuery(format.value), `${project}-composite.${format.value}`);
      saveBlob(blob, name);
      messages.info(`Exported ${name}`);
    } catch (err) {
      messages.error(`Export composite: ${(err as Error).message}`);
    } finally {
      exportButton.disabled = composite() === null;
    }
  }, { class: "btn primary", disabled: true });

  const render = () => {
    const c = composite();
    for (const el of [fov, tilt, shadow, remove, exportButton]) el.disabled = c === null;
    lock.checked = store.cameraLocked;
    if (!c) return;
    if (document.activeElement !== fov) fov.value = String(Number(c.camera.fov_y.toFixed(2)));
    if (document.activeElement !== tilt) tilt.value = String(Number(viewPitch(c.camera.eye, c.camera.target).toFixed(2)));
    shadow.checked = c.settings.shadow_catcher !== false;
    shadow.title = c.shadowCatcher || !shadow.checked ? "" : "The scene has no ground to catch the shadow (Scene panel: Ground).";
  };
  store.on("state", (s) => { render(); void showPlate(s.composite ?? null); });
  store.on("connection", ({ status }) => { if (status === "open") wanted = ""; }); // the engine may have restarted

  // the last colour picked from the plate (linear; data-linear holds it at full precision)
  const swatch = h("span", { class: "swatch" });
  const picked = h("span", { class: "muted small", "data-testid": "plate-picked" }, "—");
  const pick = async (x: number, y: number): Promise<RGB> => {
    const colour = await picks.pick(x, y, Number(radius.value) || 0);
    picked.dataset.linear = JSON.stringify(colour);
    picked.dataset.pixel = JSON.stringify([x, y]);
    picked.textContent = `(${x}, ${y}): ${colour.map((v) => v.toFixed(3)).join(", ")}`;
    swatch.style.background = linearToHex(colour.map((v) => Math.min(1, v)) as RGB);
    return colour;
  };
  thumb.addEventListener("click", (e) => {
    const c = composite();
    if (!c) return;
    const rect = thumb.getBoundingClientRect();
    const { x, y } = pixelAtFraction((e.clientX - rect.left) / rect.width, (e.clientY - rect.top) / rect.height, c.width, c.height);
    pick(x, y).then((colour) => applyPicked(app, colour), () => {});
  });

  const el = h("div", { class: "stack", "data-testid": "photo-panel" },
    thumb, hint,
    h("div", { class: "inline" }, button("Load photo…", "plate-open", () => picker.click()), picker, info),
    row("Field of view", h("div", { class: "inline" }, fov, h("span", { class: "muted small" }, "° vertical"))),
    row("Tilt", h("div", { class: "inline" }, tilt, h("span", { class: "muted small" }, "° down"))),
    row("Shadow", h("label", { class: "check" }, shadow, "catch the shadow on the ground")),
    row("Pick radius", h("div", { class: "inline" }, radius, h("span", { class: "muted small" }, "px of the photo"))),
    row("Picked", h("div", { class: "inline" }, swatch, picked)),
    row("Camera", h("label", { class: "check" }, lock, "lock while painting")),
    h("div", { class: "inline end" }, remove),
    h("hr"),
    row("Composite", format),
    h("div", { class: "inline end" }, exportButton),
  );
  return { el, load, pick };
}
