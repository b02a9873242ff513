// The camera matched to the plate, as the engine computes it (envpaint/composite/render.py
// plate_camera and pitch_of), and the horizon row of a camera. Angles in degrees.

import type { CompositeSettings, Vec3 } from "../protocol.gen";

export interface ViewCamera {
  eye: Vec3;
  target: Vec3;
  fov_y: number;
}

const RAD = Math.PI / 180;

/** Pitch in degrees below the horizontal from `tilt` or `horizon`, else null (pitch_of). */
export function pitchOf(settings: Pick<CompositeSettings, "tilt" | "horizon">, fovY: number): number | null {
  if (settings.tilt !== undefined && settings.tilt !== null) return settings.tilt;
  if (settings.horizon !== undefined && settings.horizon !== null) {
    const half = Math.tan((fovY * RAD) / 2);
    return Math.atan((1 - 2 * settings.horizon) * half) / RAD;
  }
  return null;
}

/** The matched camera: the settings' eye, target and fov_y over the project camera's, the
 * pitch from tilt or horizon (azimuth and distance kept), world +Y up. Throws an Error with
 * the engine's message when the camera looks straight up or down, or fov_y is out of range. */
export function plateCamera(settings: CompositeSettings, camera: ViewCamera): ViewCamera {
  const eye = [...(settings.eye ?? camera.eye)] as Vec3;
  let target = [...(settings.target ?? camera.target)] as Vec3;
  const fovY = settings.fov_y ?? camera.fov_y;
  if (!(fovY > 0 && fovY < 180)) throw new Error(`composite: fov_y must be between 0 and 180 degrees (got ${fovY})`);
  const view = [target[0] - eye[0], target[1] - eye[1], target[2] - eye[2]];
  const distance = Math.hypot(view[0], view[1], view[2]);
  const level = Math.hypot(view[0], view[2]);
  if (!(level > 1e-9 * distance)) throw new Error("composite: the camera looks straight up or down, so neither its azimuth nor the horizon is defined; move eye or target");
  const pitch = pitchOf(settings, fovY);
  if (pitch !== null) {
    const p = pitch * RAD;
    const forward = [(view[0] / level) * Math.cos(p), -Math.sin(p), (view[2] / level) * Math.cos(p)];
    target = [eye[0] + distance * forward[0], eye[1] + distance * forward[1], eye[2] + distance * forward[2]];
  }
  return { eye, target, fov_y: fovY };
}

/** Degrees below the horizontal of the view eye -> target. */
export function viewPitch(eye: Vec3, target: Vec3): number {
  const dx = target[0] - eye[0], dy = target[1] - eye[1], dz = target[2] - eye[2];
  return Math.atan2(-dy, Math.hypot(dx, dz)) / RAD;
}

/** The horizon's row as a fraction of the image height from the top: 0.5 - tan(p) / (2 tan(fov_y / 2)). */
export function horizonFraction(pitch: number, fovY: number): number {
  return 0.5 - Math.tan(pitch * RAD) / (2 * Math.tan((fovY * RAD) / 2));
}

/** The pitch that puts the horizon at `fraction` of the height from the top (the inverse). */
export function pitchForHorizon(fraction: number, fovY: number): number {
  return pitchOf({ horizon: fraction }, fovY)!;
}

/** The settings with a new pitch given as tilt (horizon dropped: the two may not both be set). */
export function withTilt(settings: CompositeSettings, tilt: number): CompositeSettings {
  const next: CompositeSettings = { ...settings, tilt };
  delete next.horizon;
  return next;
}
