import * as THREE from "three";
import { describe, expect, it } from "vitest";
import type { CompositeSettings, Vec3 } from "../src/protocol.gen";
import ports from "../../tests/fixtures/ports.json";
import { horizonFraction, pitchForHorizon, pitchOf, plateCamera, viewPitch, withTilt, type ViewCamera } from "../src/view/plateCamera";

// envpaint.composite.render.plate_camera / pitch_of on a 64 x 48 plate, as the Python gives
// them (tests/fixtures/ports.json, written and checked by tests/port_fixtures.py).
const BASE = ports.plate_camera.base as ViewCamera;
const ENGINE = ports.plate_camera.cases as { settings: CompositeSettings; pitch: number | null; eye: Vec3; target: Vec3; fov_y: number }[];

// Same float64 inputs, a dozen float64 operations on numbers of size ~4: the two differ by
// ~1e-14 at most (libm's trig may differ by an ulp), far inside 12 decimals.
describe("plate camera (the engine's plate_camera)", () => {
  it("has the fixture's cases", () => expect(ENGINE.length).toBeGreaterThan(4));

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

  it("refuses what the engine refuses, with its message", () => {
    expect(ports.plate_camera.refused.length).toBeGreaterThan(1);
    for (const c of ports.plate_camera.refused) {
      expect(() => plateCamera(c.settings as CompositeSettings, c.camera as ViewCamera)).toThrow(c.message);
    }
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
