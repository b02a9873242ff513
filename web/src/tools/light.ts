// The light tool (L): a click on the model places a shaped light by the chosen method
// (Reflection: where the point reflects; Illumination: facing it; Rim: behind it), computed
// by the server from the point, its normal and the eye (light.add). Shift+click re-places the
// selected light the same way (light.update with place). While the pointer hovers the model,
// the map canvas shows where the point under it would send the light (store.lightMarker).

import type { App } from "../app";
import type { LightAdd, LightPreset, LightUpdate, Vec3 } from "../protocol.gen";
import type { LightToolSettings } from "../store";
import { placedDirection } from "./lightMath";
import { perFrame, type Tool } from "./tool";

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

/** light.preset from the current view. */
export function presetMessage(name: LightPreset, eye: Vec3, target: Vec3) {
  return { type: "light.preset" as const, name, eye, target };
}

export class LightTool implements Tool {
  readonly id = "light" as const;
  readonly leftButton = "tool" as const;
  readonly cursor = "crosshair";
  readonly hint = "Light: click the model to place a light (Reflection, Illumination or Rim; Light panel). Shift+click moves the selected light.";
  private readonly marker = perFrame<{ x: number; y: number }>(({ x, y }) => this.mark(x, y));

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
    const { view, store, conn, messages } = this.app;
    const hit = view.raycast(e.clientX, e.clientY);
    if (!hit) {
      messages.info("Click on the model to place a light there.");
      return;
    }
    const selected = store.light(store.selected);
    if (e.shiftKey && selected) {
      conn.request(lightPlaceMessage(selected.id, store.lightTool, hit, view.eye)).reply.catch(this.app.fail);
      return;
    }
    conn.request(lightAddMessage(store.lightTool, hit, view.eye)).reply.then((ack) => { this.toSelect = ack.id ?? null; this.selectPlaced(); }, this.app.fail);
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
