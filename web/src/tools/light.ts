// The light tool (L): a click on the model places a shaped light by the chosen method
// (Reflection: where the point reflects; Illumination: facing it; Rim: behind it), computed
// by the server from the point, its normal and the eye (light.add). Shift+click re-places the
// selected light the same way (light.update with place), and so does a drag on the model with
// a light selected: the light follows the cursor on the map canvas (store.lightDrag) and its
// release sends one light.update, one undo step; meanwhile each new point goes to the engine
// as light.drag (at most once a frame), so the model's shading follows. While the pointer hovers the model, the map
// canvas shows where the point under it would send the light (store.lightMarker).

import type { App } from "../app";
import type { LightAdd, LightDrag, LightPreset, LightUpdate, Vec3 } from "../protocol.gen";
import type { LightToolSettings } from "../store";
import { placedDirection } from "./lightMath";
import { perFrame, type Tool } from "./tool";

/** A press that moves this many CSS px is a drag (re-placing the selected light), not a click. */
export const DRAG_PX = 4;

interface Press {
  x: number;
  y: number;
  shift: boolean;
  hit: SurfacePick;
  /** The selected light when pressed (a drag moves it). */
  light: string | null;
  dragging: boolean;
}

/** A surface hit as the tool uses it. */
export interface SurfacePick {
  point: Vec3;
  normal: Vec3;
}

/** light.add for a click: the tool's method and shape at the picked point, seen from `eye`. */
export function lightAddMessage(settings: LightToolSettings, pick: SurfacePick, eye: Vec3): Omit<LightAdd, "seq"> {
  return { type: "light.add", method: settings.method, point: pick.point, normal: pick.normal, eye, shape: settings.shape };
}

/** light.update re-placing light `id` at a click, by the tool's method (its shape kept). */
export function lightPlaceMessage(id: string, settings: LightToolSettings, pick: SurfacePick, eye: Vec3): Omit<LightUpdate, "seq"> {
  return { type: "light.update", id, place: { method: settings.method, point: pick.point, normal: pick.normal, eye } };
}

/** light.drag showing light `id` placed at a drag's point by the tool's method (recorded nowhere). */
export function lightDragMessage(id: string, settings: LightToolSettings, pick: SurfacePick, eye: Vec3): Omit<LightDrag, "seq"> {
  return { type: "light.drag", id, place: { method: settings.method, point: pick.point, normal: pick.normal, eye } };
}

/** light.preset from the current view. */
export function presetMessage(name: LightPreset, eye: Vec3, target: Vec3) {
  return { type: "light.preset" as const, name, eye, target };
}

export class LightTool implements Tool {
  readonly id = "light" as const;
  readonly leftButton = "tool" as const;
  readonly cursor = "crosshair";
  readonly hint = "Light: click the model to place a light (Reflection, Illumination or Rim; Light panel). Drag on the model, or Shift+click, to move the selected light.";
  private readonly marker = perFrame<{ x: number; y: number }>(({ x, y }) => this.mark(x, y));
  private readonly dragged = perFrame<{ x: number; y: number }>(({ x, y }) => this.follow(x, y));
  private press: Press | null = null;
  /** A light.drag of this drag reached the engine (a cancel sends preview.drop). */
  private previewed = false;

  /** The light just placed: selected once a state lists it (the ack comes before the state). */
  private toSelect: string | null = null;

  constructor(private readonly app: App) {
    app.store.on("state", () => this.selectPlaced());
  }

  private selectPlaced(): void {
    if (this.toSelect && this.app.store.light(this.toSelect)) {
      this.app.store.select(this.toSelect);
      this.toSelect = null;
    }
  }

  down(e: PointerEvent): void {
    const { view, store, messages } = this.app;
    const hit = view.raycast(e.clientX, e.clientY);
    if (!hit) {
      messages.info("Click on the model to place a light there.");
      return;
    }
    const light = store.light(store.selected)?.id ?? null;
    this.press = { x: e.clientX, y: e.clientY, shift: e.shiftKey, hit, light, dragging: false };
    if (!light) this.release(); // nothing to drag: a light goes there at once
  }

  move(e: PointerEvent): void {
    const p = this.press;
    if (!p?.light) return;
    if (!p.dragging && Math.hypot(e.clientX - p.x, e.clientY - p.y) < DRAG_PX) return;
    p.dragging = true;
    this.dragged.push({ x: e.clientX, y: e.clientY });
  }

  up(e: PointerEvent): void {
    if (this.press?.dragging) { this.move(e); this.dragged.flush(); }
    this.release();
  }

  cancel(): void {
    if (this.press?.dragging) this.app.store.emit("lightDrag", null);
    if (this.previewed) this.app.conn.send({ type: "preview.drop" }); // back to the committed lights
    this.previewed = false;
    this.press = null;
    this.dragged.drop();
    this.app.store.emit("lightMarker", null);
  }

  /** A drag's new point under the cursor (off the model: the last one kept). */
  private follow(x: number, y: number): void {
    const p = this.press;
    if (!p?.light) return;
    const hit = this.app.view.raycast(x, y);
    if (hit) p.hit = hit;
    const { store, view } = this.app;
    const centre = placedDirection(store.lightTool.method, p.hit.point, p.hit.normal, view.eye) as Vec3;
    store.emit("lightMarker", centre);
    store.emit("lightDrag", { id: p.light, centre, released: false });
    this.previewed = this.app.conn.send(lightDragMessage(p.light, store.lightTool, p.hit, view.eye)) >= 0 || this.previewed;
  }

  /** The press ends: a drag or a Shift+click re-places the selected light, a click adds one. */
  private release(): void {
    const p = this.press;
    this.press = null;
    this.dragged.drop();
    this.previewed = false; // the release's light.update (or light.add) supersedes the drag
    if (!p) return;
    const { view, store, conn } = this.app;
    if (p.light && (p.dragging || p.shift) && store.light(p.light)) {
      if (p.dragging) {
        const centre = placedDirection(store.lightTool.method, p.hit.point, p.hit.normal, view.eye) as Vec3;
        store.emit("lightDrag", { id: p.light, centre, released: true });
      }
      conn.request(lightPlaceMessage(p.light, store.lightTool, p.hit, view.eye)).reply
        .catch((err: unknown) => { store.emit("lightDrag", null); this.app.fail(err); });
      return;
    }
    conn.request(lightAddMessage(store.lightTool, p.hit, view.eye)).reply.then((ack) => { this.toSelect = ack.id ?? null; this.selectPlaced(); }, this.app.fail);
  }

  hover(e: PointerEvent | null): void {
    if (e) this.marker.push({ x: e.clientX, y: e.clientY });
    else { this.marker.drop(); this.app.store.emit("lightMarker", null); }
  }

  private mark(x: number, y: number): void {
    const hit = this.app.view.raycast(x, y);
    const { store, view } = this.app;
    store.emit("lightMarker", hit ? placedDirection(store.lightTool.method, hit.point, hit.normal, view.eye) : null);
  }
}
