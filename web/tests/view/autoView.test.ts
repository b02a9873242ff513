import { describe, expect, it } from "vitest";
import * as THREE from "three";
import { chooseView, CLIP_SHARE, envPeak, luminances, OBJECT_WHITE, quantile } from "../../src/view/autoView";

describe("the first view", () => {
  it("stays at 0 EV when nothing clips, and shows the environment", () => {
    const object = Float32Array.from({ length: 100 }, (_, i) => 0.4 * i / 99);
    expect(chooseView(object, new Float32Array(50).fill(0.5), false)).toEqual({ exposure: 0, backdrop: "env" });
  });

  it("darkens until the object's bright end is below white, in 0.1 EV steps", () => {
    const object = Float32Array.from({ length: 1000 }, (_, i) => 3 * i / 999);
    const { exposure } = chooseView(object, [], false);
    const p99 = quantile(object, 0.99);
    expect(p99 * Math.pow(2, exposure)).toBeLessThanOrEqual(OBJECT_WHITE);
    expect(p99 * Math.pow(2, exposure + 0.1)).toBeGreaterThan(OBJECT_WHITE);
    expect(Math.round(exposure * 10) / 10).toBe(exposure);
  });

  it("puts grey behind the model when the environment in view would clip", () => {
    const object = new Float32Array(10).fill(2); // -> -1.3 EV
    const sky = new Float32Array(1000).fill(1);
    const bright = (n: number) => { const s = sky.slice(); s.fill(20, 0, n); return s; };
    expect(chooseView(object, bright(Math.floor(1000 * CLIP_SHARE)), false).backdrop).toBe("env");
    expect(chooseView(object, bright(Math.floor(1000 * CLIP_SHARE) + 1), false).backdrop).toBe("grey");
  });

  it("keeps the photo at its own exposure", () => {
    expect(chooseView(new Float32Array(10).fill(30), new Float32Array(10).fill(30), true)).toEqual({ exposure: 0, backdrop: "photo" });
  });

  it("reads luminance of vertex ranges and the environment in the Mitsuba layout", () => {
    const radiance = Float32Array.from([1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1]);
    expect(Array.from(luminances(radiance, [{ offset: 1, count: 2 }, { offset: 3, count: 1 }]))).toEqual(
      [0.7152, 0.0722, 1].map((v) => Math.fround(v)));
    // a 4 x 2 map: row 0 is +Y; the column of -Z is u = 0
    const env = new Float32Array(4 * 2 * 3);
    env[3 * 0] = 7; // row 0, column 0
    env[3 * (4 + 2) + 2] = 5; // row 1, column 2: just past u = 0.5 (+Z)
    expect(envPeak(env, 2, 4, new THREE.Vector3(0.01, 1, -1).normalize())).toBe(7);
    expect(envPeak(env, 2, 4, new THREE.Vector3(-0.01, -1, 1).normalize())).toBe(5);
  });
});
