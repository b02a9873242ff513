import { describe, expect, it } from "vitest";
import * as THREE from "three";
import { clampRadiusPx, farEnough, radiusPxToWorld, RADIUS_PX_MAX, RADIUS_PX_MIN } from "../../src/tools/brushMath";

describe("radiusPxToWorld", () => {
  it("half the canvas height spans d tan(fov/2)", () => {
    expect(radiusPxToWorld(360, 2, 90, 720)).toBeCloseTo(2, 12);
  });

  it("a disc of that world radius projects to the brush's pixel radius (three.js camera)", () => {
    const H = 720, W = 960;
    const camera = new THREE.PerspectiveCamera(40, W / H, 0.01, 100);
    camera.position.set(0.3, 1.2, 3.2);
    camera.lookAt(0, 0.45, 0);
    camera.updateMatrixWorld();
    const toPx = (p: THREE.Vector3) => { const v = p.clone().project(camera); return new THREE.Vector2((v.x + 1) * W / 2, (1 - v.y) * H / 2); };
    // a point on the view axis, and one offset perpendicular to the view ray
    const dir = new THREE.Vector3(); camera.getWorldDirection(dir);
    const d = 2.7;
    const hit = camera.position.clone().addScaledVector(dir, d);
    const up = new THREE.Vector3(0, 1, 0).applyQuaternion(camera.quaternion);
    const r = radiusPxToWorld(25, d, camera.fov, H);
    const px = toPx(hit).distanceTo(toPx(hit.clone().addScaledVector(up, r)));
    expect(px).toBeCloseTo(25, 6);
  });

  it("refuses a zero-height canvas", () => {
    expect(() => radiusPxToWorld(10, 1, 40, 0)).toThrow(/canvas height/);
  });
});

describe("stroke spacing", () => {
  it("takes the first point, then only points at least radius/3 away", () => {
    expect(farEnough(undefined, [0, 0, 0], 0.3)).toBe(true);
    expect(farEnough([0, 0, 0], [0.099, 0, 0], 0.3)).toBe(false);
    expect(farEnough([0, 0, 0], [0.1, 0, 0], 0.3)).toBe(true);
    expect(farEnough([0, 0, 0], [0.06, 0.08, 0], 0.3)).toBe(true); // |(0.06, 0.08)| = 0.1
  });

  it("clamps the pixel radius to the slider range", () => {
    expect(clampRadiusPx(0)).toBe(RADIUS_PX_MIN);
    expect(clampRadiusPx(1e6)).toBe(RADIUS_PX_MAX);
    expect(clampRadiusPx(33)).toBe(33);
  });
});
