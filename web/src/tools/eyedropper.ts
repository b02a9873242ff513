// Eyedropper: a click on the model picks the linear radiance shown at the nearest vertex of the
// hit (read back exactly from the PRT shader, before exposure and sRGB); the reference image
// panel handles clicks on a loaded photo itself (ui/image.ts).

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
  readonly hint = "Eyedropper: click the model (or the reference image) to pick its colour.";

  constructor(private readonly app: App) {}

  down(e: PointerEvent): void {
    const picked = this.pick(e.clientX, e.clientY);
    if (picked) applyPicked(this.app, picked);
  }

  /** The linear radiance under a client position, or null off the model. */
  pick(clientX: number, clientY: number): RGB | null {
    const { view, store } = this.app;
    const hit = view.raycast(clientX, clientY);
    const positions = store.scene?.arrays.positions?.data;
    if (!hit || !positions || !view.prt) return null;
    const k = nearestVertex(positions, hit.point);
    const radiance = view.readbackRadiance();
    return [radiance[3 * k], radiance[3 * k + 1], radiance[3 * k + 2]];
  }
}

/** Makes a picked linear colour the brush colour (intensity > 1 when it is HDR). */
export function applyPicked(app: App, linear: RGB): void {
  const { hex, intensity } = splitHdr(linear);
  app.store.setBrush({ hex, intensity });
}
