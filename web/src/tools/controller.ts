// Routes the viewport's left-button pointer events to the active tool, draws the brush
// cursor circle, and switches tools (which also switches what the left button does).

import type { App } from "../app";
import type { ToolId } from "../keys";
import { BrushTool } from "./brush";
import { EyedropperTool } from "./eyedropper";
import { LightTool } from "./light";
import { MoveTool } from "./move";
import { RotateTool } from "./rotate";
import type { Tool } from "./tool";

/** The status hint's note while the camera is locked. */
export const LOCKED_HINT = "Camera locked: orbit, pan and zoom are off (painting still works).";

const orbitTool: Tool = {
  id: "orbit", leftButton: "orbit", cursor: "grab",
  hint: "Orbit: left-drag orbits, middle-drag pans, wheel zooms.",
};

export class ToolController {
  readonly tools: Record<ToolId, Tool>;
  private active: Tool;
  private dragging: number | null = null;
  private readonly circle: HTMLElement;
  private lastPointer: { x: number; y: number; inside: boolean } = { x: 0, y: 0, inside: false };

  constructor(private readonly app: App, circle: HTMLElement) {
    this.circle = circle;
    this.tools = {
      diffuse: new BrushTool(app, "diffuse"),
      specular: new BrushTool(app, "specular"),
      eyedropper: new EyedropperTool(app),
      rotate: new RotateTool(app),
      orbit: orbitTool,
      move: new MoveTool(app),
      light: new LightTool(app),
    };
    this.active = this.tools[app.store.tool];
    const canvas = app.view.renderer.domElement;
    canvas.addEventListener("pointerdown", (e) => this.onDown(e));
    canvas.addEventListener("pointermove", (e) => this.onMove(e));
    canvas.addEventListener("pointerup", (e) => this.onUp(e));
    canvas.addEventListener("pointercancel", () => this.cancel());
    canvas.addEventListener("lostpointercapture", (e) => { if (e.pointerId === this.dragging) this.cancel(); });
    canvas.addEventListener("pointerleave", () => { this.lastPointer.inside = false; this.updateCircle(); this.active.hover?.(null); });
    app.store.on("tool", (id) => this.activate(id));
    app.store.on("brush", () => this.updateCircle());
    this.activate(app.store.tool);
  }

  /** The active tool; while the camera is locked its hint says so. */
  get current(): Tool {
    if (!this.app.store.cameraLocked) return this.active;
    const hint = this.active.leftButton === "orbit" ? LOCKED_HINT : `${this.active.hint} ${LOCKED_HINT}`;
    return Object.assign(Object.create(this.active) as Tool, { hint });
  }

  private activate(id: ToolId): void {
    if (this.tools[id] === this.active && this.app.view.renderer.domElement.style.cursor) return; // the same tool again
    if (this.dragging !== null) this.cancel();
    this.active.hover?.(null);
    this.active = this.tools[id];
    this.app.view.setLeftButton(this.active.leftButton);
    this.app.view.renderer.domElement.style.cursor = this.active.cursor;
    this.updateCircle();
  }

  private onDown(e: PointerEvent): void {
    if (e.button !== 0 || this.active.leftButton === "orbit" || this.dragging !== null) return;
    this.dragging = e.pointerId;
    this.app.view.renderer.domElement.setPointerCapture(e.pointerId);
    this.app.view.renderer.domElement.focus({ preventScroll: true });
    this.active.down?.(e);
  }

  private onMove(e: PointerEvent): void {
    this.lastPointer = { x: e.clientX, y: e.clientY, inside: true };
    this.updateCircle();
    if (e.pointerId === this.dragging) this.active.move?.(e);
    else if (this.dragging === null && e.buttons === 0) this.active.hover?.(e);
  }

  private onUp(e: PointerEvent): void {
    if (e.pointerId !== this.dragging || e.button !== 0) return;
    this.dragging = null;
    this.active.up?.(e);
  }

  cancel(): void {
    if (this.dragging === null) return;
    this.dragging = null;
    this.active.cancel?.();
  }

  /** The brush's screen-size circle under the pointer (brush tools only). */
  private updateCircle(): void {
    const isBrush = this.active.id === "diffuse" || this.active.id === "specular";
    if (!isBrush || !this.lastPointer.inside) {
      this.circle.hidden = true;
      return;
    }
    const r = this.app.store.brush.radiusPx;
    const rect = this.app.view.container.getBoundingClientRect();
    this.circle.hidden = false;
    this.circle.style.width = this.circle.style.height = `${2 * r}px`;
    this.circle.style.transform = `translate(${this.lastPointer.x - rect.left - r}px, ${this.lastPointer.y - rect.top - r}px)`;
    this.circle.classList.toggle("specular", this.active.id === "specular");
  }
}
