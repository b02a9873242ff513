// Diffuse and specular brushes: a drag on the model becomes a stroke of surface points.
// Each new point sends stroke.preview (solved live); the release sends stroke.add.

import type { App } from "../app";
import type { Brush, StrokeInput, Vec3 } from "../protocol.gen";
import { cssColour } from "../colour";
import { farEnough, radiusPxToWorld } from "./brushMath";
import { perFrame, type Tool } from "./tool";

const MAX_POINTS = 4096;

export class BrushTool implements Tool {
  readonly leftButton = "tool" as const;
  readonly cursor = "none";
  readonly hint: string;
  private points: Vec3[] = [];
  private radius = 0;
  private active = false;
  private previewed = false; // a preview of this stroke reached the engine
  private readonly preview = perFrame<StrokeInput>((stroke) => {
    this.previewed = this.app.conn.send({ type: "stroke.preview", stroke }) >= 0 || this.previewed;
  });

  constructor(private readonly app: App, readonly id: Brush) {
    this.hint = id === "diffuse"
      ? "Diffuse brush: paint the colour the surface should have. [ ] size, right-drag orbits."
      : "Specular brush: paint a highlight as seen from here. [ ] size, right-drag orbits.";
  }

  down(e: PointerEvent): void {
    this.active = true;
    this.previewed = false;
    this.points = [];
    this.radius = 0;
    this.addAt(e.clientX, e.clientY);
  }

  move(e: PointerEvent): void {
    if (!this.active) return;
    const events = typeof e.getCoalescedEvents === "function" ? e.getCoalescedEvents() : [];
    for (const c of events.length ? events : [e]) this.addAt(c.clientX, c.clientY);
  }

  up(e: PointerEvent): void {
    if (!this.active) return;
    this.addAt(e.clientX, e.clientY);
    this.active = false;
    this.preview.drop();
    this.app.view.paintOverlay.clear();
    this.app.view.requestRender();
    if (this.points.length === 0) return;
    const seq = this.app.conn.send({ type: "stroke.add", stroke: this.stroke() });
    if (seq < 0) this.app.messages.error("Not connected to the envpaint engine: the stroke was not recorded.");
    else this.app.strokeReleased(seq);
    this.points = [];
  }

  cancel(): void {
    this.active = false;
    this.points = [];
    this.preview.drop();
    if (this.previewed) this.app.conn.send({ type: "preview.drop" }); // back to the committed lights
    this.previewed = false;
    this.app.view.paintOverlay.clear();
    this.app.view.requestRender();
  }

  private stroke(): StrokeInput {
    return {
      brush: this.id,
      color: this.app.store.colour,
      points: this.points as [Vec3, ...Vec3[]],
      radius: this.radius,
      eye: this.app.view.eye,
    };
  }

  private addAt(clientX: number, clientY: number): void {
    if (this.points.length >= MAX_POINTS) return;
    const hit = this.app.view.raycast(clientX, clientY);
    if (!hit) return;
    if (this.radius === 0) {
      const { view, store } = this.app;
      this.radius = radiusPxToWorld(store.brush.radiusPx, hit.distance, view.camera.fov, view.heightPx);
    }
    if (!farEnough(this.points[this.points.length - 1], hit.point, this.radius)) return;
    this.points.push(hit.point);
    this.app.view.paintOverlay.show(this.points, this.radius, cssColour(this.app.store.colour));
    this.app.view.requestRender();
    this.preview.push(this.stroke());
  }
}
