// Reference image panel: load a PNG/JPEG (also the "photo" backdrop); clicking it picks the
// colour averaged over 5 x 5 pixels, decoded from sRGB to linear.

import type { App } from "../app";
import { averageSrgb8 } from "../colour";
import { applyPicked } from "../tools/eyedropper";
import { button, filePicker, h } from "./dom";

/** The top-left corner and size of the 5 x 5 (or smaller, at edges) window around (x, y). */
export function sampleWindow(x: number, y: number, width: number, height: number, size = 5): { x0: number; y0: number; w: number; h: number } {
  const half = Math.floor(size / 2);
  const x0 = Math.max(0, Math.min(width - 1, Math.floor(x)) - half);
  const y0 = Math.max(0, Math.min(height - 1, Math.floor(y)) - half);
  return { x0, y0, w: Math.min(size, width - x0), h: Math.min(size, height - y0) };
}

export function imagePanel(app: App): { el: HTMLElement; load(file: File): Promise<void> } {
  const canvas = h("canvas", { class: "ref-image", "data-testid": "image-canvas", hidden: true, title: "Click to pick a colour (5 × 5 px average)" });
  const ctx = canvas.getContext("2d", { willReadFrequently: true })!;
  const hint = h("p", { class: "muted small", "data-testid": "image-empty" }, "Load a photo to pick colours from it, or to show it behind the model (Backdrop: Photo).");
  const load = async (file: File) => {
    let bitmap: ImageBitmap;
    try {
      bitmap = await createImageBitmap(file, { colorSpaceConversion: "none" });
    } catch {
      app.messages.error(`${file.name}: not a PNG or JPEG image this browser can read.`);
      return;
    }
    canvas.width = bitmap.width;
    canvas.height = bitmap.height;
    ctx.drawImage(bitmap, 0, 0);
    bitmap.close();
    canvas.hidden = false;
    hint.hidden = true;
    app.store.emit("photo", canvas);
  };
  canvas.addEventListener("click", (e) => {
    const rect = canvas.getBoundingClientRect();
    const x = ((e.clientX - rect.left) / rect.width) * canvas.width;
    const y = ((e.clientY - rect.top) / rect.height) * canvas.height;
    const win = sampleWindow(x, y, canvas.width, canvas.height);
    applyPicked(app, averageSrgb8(ctx.getImageData(win.x0, win.y0, win.w, win.h).data));
  });
  const picker = filePicker("image-file", "image/png,image/jpeg", (f) => void load(f));
  const el = h("div", { class: "stack" }, canvas, hint,
    h("div", { class: "inline" }, button("Load image…", "image-open", () => picker.click()), picker,
      button("Show behind model", "image-backdrop", () => app.store.setBackdrop("photo"))));
  return { el, load };
}
