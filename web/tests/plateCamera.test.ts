import * as THREE from "three";
import { describe, expect, it } from "vitest";
import type { CompositeSettings, Vec3 } from "../src/protocol.gen";
import { horizonFraction, pitchForHorizon, pitchOf, plateCamera, viewPitch, withTilt } from "../src/view/plateCamera";

// envpaint.composite.render.plate_camera / pitch_of on a 64 x 48 plate, printed by Python
// for the project camera below.
const BASE = { eye: [0.3, 1.2, 3.2] as Vec3, target: [0.1, 0.45, -0.2] as Vec3, fov_y: 40 };
const ENGINE: { settings: CompositeSettings; pitch: number | null; eye: Vec3; target: Vec3; fov_y: number }[] = [
  { settings: { plate: "p.png" }, pitch: null, eye: [0.3, 1.2, 3.2], target: [0.1, 0.45, -0.2], fov_y: 40 },
  { settings: { plate: "p.png", tilt: 12 }, pitch: 12, eye: [0.3, 1.2, 3.2], target: [0.09968345468949721, 0.47491263580797827, -0.20538127027854802], fov_y: 40 },
  { settings: { plate: "p.png", horizon: 0.35, fov_y: 55 }, pitch: 8.876191113824037, eye: [0.3, 1.2, 3.2], target: [0.09766083553360735, 0.661882790014842, -0.23976579592867564], fov_y: 55 },
  { settings: { plate: "p.png", tilt: -20, eye: [1, 0.5, 2], target: [0, 0.3, 0], fov_y: 30 }, pitch: -20, eye: [1, 0.5, 2], target: [0.05655609635126424, 1.2678333174199823, 0.11311219270252848], fov_y: 30 },
  { settings: { plate: "p.png", horizon: 0.8 }, pitch: -12.318971441334845, eye: [0.3, 1.2, 3.2], target: [0.09992359700679082, 1.9440669055513071, -0.20129885088455657], fov_y: 40 },
];

describe("plate camera (the engine's plate_camera)", () => {
  it.each(ENGINE.map((c, i) => [i, c] as const))("case %i matches the Python numbers", (_i, c) => {
    const cam = plateCamera(c.settings, BASE);
    const pitch = pitchOf(c.settings, cam.fov_y);
    if (c.pitch === null) expect(pitch).toBeNull();
    else expect(pitch).toBeCloseTo(c.pitch, 10);
    expect(cam.fov_y).toBe(c.fov_y);
    for (let k = 0; k < 3; k++) {
      expect(cam.eye[k]).toBeCloseTo(c.eye[k], 12);
      expect(cam.target[k]).toBeCloseTo(c.target[k], 12);
    }
    if (c.pitch !== null) expect(viewPitch(cam.eye, cam.target)).toBeCloseTo(c.pitch, 9);
  });

  it("refuses a camera looking straight down, and a bad fov", () => {
    expect(() => plateCamera({ plate: "p" }, { eye: [0, 2, 0], target: [0, 0, 0], fov_y: 40 })).toThrow(/straight up or down/);
    expect(() => plateCamera({ plate: "p", fov_y: 180 }, BASE)).toThrow(/fov_y/);
  });

  it("horizon fraction and pitch are inverses; tilt replaces horizon", () => {
    for (const f of [0.1, 0.35, 0.5, 0.8]) expect(horizonFraction(pitchForHorizon(f, 47), 47)).toBeCloseTo(f, 12);
    expect(horizonFraction(0, 30)).toBe(0.5);
    expect(withTilt({ plate: "p", horizon: 0.3, fov_y: 20 }, 5)).toEqual({ plate: "p", tilt: 5, fov_y: 20 });
  });

  it("the horizon row is where three.js projects a far level point", () => {
    for (const c of ENGINE) {
      const cam = plateCamera(c.settings, BASE);
      const camera = new THREE.PerspectiveCamera(cam.fov_y, 64 / 48, 0.01, 1e6);
      camera.position.set(...cam.eye);
      camera.lookAt(new THREE.Vector3(...cam.target));
      camera.updateMatrixWorld();
      const dx = cam.target[0] - cam.eye[0], dz = cam.target[2] - cam.eye[2];
      const far = new THREE.Vector3(cam.eye[0] + 1e4 * dx, cam.eye[1], cam.eye[2] + 1e4 * dz).project(camera);
      const pitch = viewPitch(cam.eye, cam.target);
      expect((1 - far.y) / 2).toBeCloseTo(horizonFraction(pitch, cam.fov_y), 4);
    }
  });
});
