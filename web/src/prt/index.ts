// The viewport's PRT shading (docs/viewport.md): `PrtScene` in scene.ts, built from a scene
// frame's `gpu` metadata and arrays.

import { PrtScene } from "./scene";
import type { ArrayInput } from "./data";

export { PrtScene } from "./scene";
export type { ArrayInput, PrtMeta, PrtObjectMeta } from "./data";

/** A PrtScene for a scene frame's `gpu` metadata and its arrays. */
export function buildPrtScene(meta: unknown, arrays: Record<string, ArrayInput>): PrtScene {
  return new PrtScene(meta, arrays);
}
