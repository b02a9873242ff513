// The horizon handle of plate mode: a horizontal line over the canvas at the matched camera's
// horizon row. Dragging it reports the new row (a fraction of the canvas height from the top);
// the viewport turns that into a pitch and moves the camera, and commits it on release.

import type { Rect } from "./plate";

export class HorizonHandle {
  readonly el: HTMLElement;
  /** Called while dragging and once on release, with the row as a fraction from the top. */
  onDrag: (fraction: number) => void = () => {};
  onRelease: (fraction: number) => void = () => {};
  private dragging: number | null = null;
  private canvasRect: Rect = { left: 0, top: 0, width: 1, height: 1 };
  private fraction = 0.5;

  constructor(container: HTMLElement, private readonly canvas: HTMLCanvasElement) {
    const line = document.createElement("div");
    line.className = "horizon-line";
    const label = document.createElement("span");
    label.textContent = "horizon";
    label.className = "horizon-label";
    this.el = document.createElement("div");
    this.el.dataset.testid = "horizon-handle";
    this.el.title = "Drag to set the camera's tilt (the horizon of the photo)";
    this.el.className = "horizon-handle";
    this.el.hidden = true;
    this.el.append(line, label);
    container.append(this.el);
    this.el.addEventListener("pointerdown", (e) => {
      if (e.button !== 0) return;
      e.preventDefault();
      this.dragging = e.pointerId;
      this.el.setPointerCapture(e.pointerId);
    });
    this.el.addEventListener("pointermove", (e) => {
      if (e.pointerId === this.dragging) this.onDrag(this.fractionAt(e.clientY));
    });
    const end = (e: PointerEvent) => {
      if (e.pointerId !== this.dragging) return;
      this.dragging = null;
      this.onRelease(this.fractionAt(e.clientY));
    };
    this.el.addEventListener("pointerup", end);
    this.el.addEventListener("pointercancel", end);
  }

  get active(): boolean {
    return this.dragging !== null;
  }

  /** The handle's row now (fraction of the canvas height from the top), or null when hidden. */
  get row(): number | null {
    return this.el.hidden ? null : this.fraction;
  }

  private fractionAt(clientY: number): number {
    const r = this.canvas.getBoundingClientRect();
    return Math.min(1, Math.max(0, (clientY - r.top) / r.height));
  }

  /** Shows the line at `fraction` of the canvas (kept on it) or hides it (null). `canvas` is
   * the canvas' rect inside the container. */
  place(canvas: Rect, fraction: number | null): void {
    if (fraction === null || !Number.isFinite(fraction)) {
      this.el.hidden = true;
      if (this.dragging !== null) { this.el.releasePointerCapture(this.dragging); this.dragging = null; }
      return;
    }
    this.canvasRect = canvas;
    this.fraction = Math.min(1, Math.max(0, fraction));
    const r = this.canvasRect;
    this.el.hidden = false;
    this.el.style.left = `${r.left}px`;
    this.el.style.width = `${r.width}px`;
    this.el.style.top = `${r.top + this.fraction * r.height}px`;
  }
}
