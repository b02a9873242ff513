// Pure geometry of the brush: screen radius to world radius, point spacing along a stroke.

import type { Vec3 } from "../protocol.gen";

/**
 * World radius of a brush of `radiusPx` screen pixels at a hit point `distance` from the eye:
 * r_world = r_px * 2 d tan(fov_y / 2) / H, with H the canvas height in the same pixels.
 */
export function radiusPxToWorld(radiusPx: number, distance: number, fovYDegrees: number, canvasHeightPx: number): number {
  if (!(canvasHeightPx > 0)) throw new Error(`canvas height must be > 0 (got ${canvasHeightPx})`);
  return (radiusPx * 2 * distance * Math.tan((fovYDegrees * Math.PI) / 360)) / canvasHeightPx;
}

export function distance3(a: Vec3, b: Vec3): number {
  return Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

/** Spacing rule: a new point joins the stroke only if it is at least radius/3 from the previous one. */
export function farEnough(previous: Vec3 | undefined, next: Vec3, radiusWorld: number): boolean {
  return previous === undefined || distance3(previous, next) >= radiusWorld / 3;
}

/** Clamps the brush's screen radius to the slider's range. */
export function clampRadiusPx(px: number): number {
  return Math.min(RADIUS_PX_MAX, Math.max(RADIUS_PX_MIN, px));
}

export const RADIUS_PX_MIN = 2;
export const RADIUS_PX_MAX = 200;
