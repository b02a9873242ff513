// Eyedropper: a click on the model picks the linear radiance shown at the nearest vertex of the
// hit (read back exactly from the PRT shader, before exposure and sRGB). With the photo shown
// behind the model, a click anywhere else (the photo, or the invisible ground that catches the
// shadow) picks the photo's own colour there (plate.pick, averaged over the Photo panel's
// radius); the Photo panel's thumbnail picks the same way.

import type { App } from "../app";
import type { Vec3 } from "../protocol.gen";
import { splitHdr, type RGB } from "../colour";
import type { Tool } from "./tool";

/** Index of the vertex nearest to `p` in a flat (n * 3) position array. */
export function nearestVertex(positions: ArrayLike<number>, p: Vec3): number {
  let best = -1;
  let bestD = Infinity;
  for (let i = 0; i < positions.length / 3; i++) {
    const dx = positions[3 * i] - p[0], dy = positions[3 * i + 1] - p[1], dz = positions[3 * i + 2] - p[2];
    const d = dx * dx + dy * dy + dz * dz;
    if (d < bestD) { bestD = d; best = i; }
  }
  return best;
}

export class EyedropperTool implements Tool {
  readonly id = "eyedropper" as const;
  readonly leftButton = "tool" as const;
  readonly cursor = "crosshair";
  readonly hint = "Eyedropper: click the model, or the photo behind it, to pick its colour.";

  constructor(private readonly app: App) {}

  down(e: PointerEvent): void {
    const picked = this.pick(e.clientX, e.clientY);
    if (picked) return applyPicked(this.app, picked);
    const pixel = this.platePixel(e.clientX, e.clientY);
    if (pixel) this.app.pickPlate(pixel.x, pixel.y).then((c) => applyPicked(this.app, c), () => {});
  }

  /** The linear radiance under a client position, or null off the model (the ground, in plate mode). */
  pick(clientX: number, clientY: number): RGB | null {
    const { view, store } = this.app;
    const hit = view.raycast(clientX, clientY);
    const positions = store.scene?.arrays.positions?.data;
    if (!hit || !positions || !view.prt) return null;
    const k = nearestVertex(positions, hit.point);
    if (this.plateShown() && onGround(store.scene?.frame.gpu, k)) return null;
    const radiance = view.readbackRadiance();
    return [radiance[3 * k], radiance[3 * k + 1], radiance[3 * k + 2]];
  }

  private plateShown(): boolean {
    return this.app.store.backdrop === "photo" && !!this.app.store.state?.composite;
  }

  /** The plate pixel under a client position while the photo is shown (centres at integers), else null. */
  private platePixel(clientX: number, clientY: number): { x: number; y: number } | null {
    if (!this.plateShown()) return null;
    const p = this.app.view.platePixelAt(clientX, clientY);
    return p && { x: Math.round(p.x), y: Math.round(p.y) }; // the pixel under the click
  }
}

/** Whether vertex k belongs to a ground object (the scene frame's meta.objects). */
export function onGround(meta: unknown, k: number): boolean {
  const objects = (meta as { objects?: { vertexOffset: number; vertexCount: number; ground?: boolean }[] } | undefined)?.objects ?? [];
  return objects.some((o) => o.ground === true && k >= o.vertexOffset && k < o.vertexOffset + o.vertexCount);
}

/** Makes a picked linear colour the brush colour (intensity > 1 when it is HDR). */
export function applyPicked(app: App, linear: RGB): void {
  const { hex, intensity } = splitHdr(linear);
  app.store.setBrush({ hex, intensity });
}
