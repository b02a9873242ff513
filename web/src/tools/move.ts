// Move stroke: drag the selected stroke over the surface. Every point is re-projected: its
// screen position plus the drag's screen offset, cast back onto the model.

import type { App } from "../app";
import type { StrokeState, Vec3 } from "../protocol.gen";
import { cssColour } from "../colour";
import { perFrame, type Tool } from "./tool";

interface Drag {
  stroke: StrokeState;
  startX: number;
  startY: number;
  startHit: Vec3;
  screen: [number, number][];
  points: Vec3[];
  previewed: boolean; // a preview of the moved stroke reached the engine
}

export class MoveTool implements Tool {
  readonly id = "move" as const;
  readonly leftButton = "tool" as const;
  readonly cursor = "move";
  readonly hint = "Move: select a stroke in the list, then drag it over the surface.";
  private drag: Drag | null = null;
  private readonly preview = perFrame<Drag>((d) => this.sendPreview(d));

  constructor(private readonly app: App) {}

  down(e: PointerEvent): void {
    const stroke = this.app.store.stroke(this.app.store.selected);
    if (!stroke) {
      this.app.messages.info("Select a stroke in the Strokes list first, then drag it.");
      return;
    }
    const hit = this.app.view.raycast(e.clientX, e.clientY);
    if (!hit) return;
    this.drag = {
      stroke, startX: e.clientX, startY: e.clientY, startHit: hit.point,
      screen: stroke.points.map((p) => this.app.view.worldToScreen(p)),
      points: stroke.points.map((p) => [...p] as Vec3), previewed: false,
    };
  }

  move(e: PointerEvent): void {
    const d = this.drag;
    if (!d) return;
    this.reproject(d, e.clientX, e.clientY);
    this.app.view.paintOverlay.show(d.points, d.stroke.radius, cssColour(d.stroke.color));
    this.app.view.requestRender();
    this.preview.push(d);
  }

  up(e: PointerEvent): void {
    const d = this.drag;
    if (!d) return;
    this.drag = null;
    this.preview.drop();
    this.reproject(d, e.clientX, e.clientY);
    this.app.view.paintOverlay.clear();
    this.app.view.requestRender();
    if (e.clientX === d.startX && e.clientY === d.startY) return;
    this.app.conn.send({ type: "stroke.update", id: d.stroke.id, changes: { points: d.points as [Vec3, ...Vec3[]] } });
  }

  cancel(): void {
    if (this.drag?.previewed) this.app.conn.send({ type: "preview.drop" }); // back to the committed lights
    this.drag = null;
    this.preview.drop();
    this.app.view.paintOverlay.clear();
  }

  private reproject(d: Drag, x: number, y: number): void {
    const dx = x - d.startX, dy = y - d.startY;
    const hit = this.app.view.raycast(x, y);
    // where a point's own ray misses the model, it follows the cursor's world displacement
    const shift = hit ? hit.point.map((v, k) => v - d.startHit[k]) : null;
    d.points = d.stroke.points.map((p, k) => {
      const h = this.app.view.raycast(d.screen[k][0] + dx, d.screen[k][1] + dy);
      if (h) return h.point;
      return shift ? (p.map((v, c) => v + shift[c]) as Vec3) : ([...p] as Vec3);
    });
  }

  private sendPreview(d: Drag): void {
    const s = d.stroke;
    d.previewed = this.app.conn.send({
      type: "stroke.preview", replaces: s.id,
      stroke: { brush: s.brush, color: s.color, points: d.points as [Vec3, ...Vec3[]], radius: s.radius, eye: s.eye },
    }) >= 0 || d.previewed;
  }
}
