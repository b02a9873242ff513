// The view a project opens with when it has none saved (docs/viewport.md, "The first view"):
// 0 EV (a painted colour shows as itself) unless the object's bright end would clip, then
// the exposure that puts it just below white; the environment behind the model unless at
// that exposure it would be white over more than 1 % of the backdrop in view, then grey.
// With a photo, 0 EV and the photo: the photo is the reference.

import * as THREE from "three";
import type { BackdropMode } from "./background";

/** The object's 99th-percentile luminance is put at this fraction of white. */
export const OBJECT_WHITE = 0.85;
/** At most this share of the backdrop in view may clip before it is swapped for grey. */
export const CLIP_SHARE = 0.01;
const LUMA = [0.2126, 0.7152, 0.0722];

export interface ViewChoice {
  exposure: number;
  backdrop: BackdropMode;
}

/** The q-quantile (0..1) of `values` (nearest rank); 0 for none. */
export function quantile(values: ArrayLike<number>, q: number): number {
  if (values.length === 0) return 0;
  const sorted = Float64Array.from(values).sort();
  return sorted[Math.min(sorted.length - 1, Math.max(0, Math.ceil(q * sorted.length) - 1))];
}

/** The first view: `objectLuminance` are the object's vertices' linear luminances, `backdrop`
 * the brightest channel of the environment along view rays that miss the scene. */
export function chooseView(objectLuminance: ArrayLike<number>, backdrop: ArrayLike<number>, photo: boolean): ViewChoice {
  if (photo) return { exposure: 0, backdrop: "photo" };
  const bright = quantile(objectLuminance, 0.99);
  const stops = bright > 0 ? Math.log2(OBJECT_WHITE / bright) : 0;
  const exposure = Math.max(-8, Math.min(0, Math.floor(stops * 10) / 10)); // the slider's 0.1 EV steps
  const scale = Math.pow(2, exposure);
  let clipped = 0;
  for (let i = 0; i < backdrop.length; i++) if (backdrop[i] * scale >= 1) clipped++;
  const share = backdrop.length ? clipped / backdrop.length : 0;
  return { exposure, backdrop: share > CLIP_SHARE ? "grey" : "env" };
}

/** Linear luminance of the vertices in [offset, offset + count) of a flat (N, 3) radiance. */
export function luminances(radiance: Float32Array, ranges: { offset: number; count: number }[]): Float32Array {
  const total = ranges.reduce((n, r) => n + r.count, 0);
  const out = new Float32Array(total);
  let k = 0;
  for (const { offset, count } of ranges) {
    for (let v = offset; v < offset + count; v++) {
      out[k++] = LUMA[0] * radiance[3 * v] + LUMA[1] * radiance[3 * v + 1] + LUMA[2] * radiance[3 * v + 2];
    }
  }
  return out;
}

/** The environment's brightest channel along `dir` (Mitsuba layout, nearest texel; (h, w, 3)). */
export function envPeak(env: Float32Array, height: number, width: number, dir: THREE.Vector3): number {
  const u = (Math.atan2(dir.x, -dir.z) / (2 * Math.PI) + 1) % 1;
  const t = Math.acos(Math.max(-1, Math.min(1, dir.y))) / Math.PI;
  const col = Math.min(width - 1, Math.floor(u * width));
  const row = Math.min(height - 1, Math.max(0, Math.round(t * (height - 1))));
  const p = 3 * (row * width + col);
  return Math.max(env[p], env[p + 1], env[p + 2]);
}

/** The environment's peak along a `cols` x `rows` grid of view rays that hit none of `meshes`. */
export function backdropSamples(camera: THREE.PerspectiveCamera, meshes: THREE.Object3D[], env: Float32Array,
  height: number, width: number, cols = 48, rows = 32): Float32Array {
  const caster = new THREE.Raycaster();
  caster.firstHitOnly = true;
  camera.updateMatrixWorld();
  const out: number[] = [];
  const ndc = new THREE.Vector2();
  for (let j = 0; j < rows; j++) {
    for (let i = 0; i < cols; i++) {
      ndc.set(((i + 0.5) / cols) * 2 - 1, 1 - ((j + 0.5) / rows) * 2);
      caster.setFromCamera(ndc, camera);
      if (caster.intersectObjects(meshes, false).length > 0) continue;
      out.push(envPeak(env, height, width, caster.ray.direction));
    }
  }
  return Float32Array.from(out);
}
