import { describe, expect, it } from "vitest";
import { groundFade } from "../../src/view/groundFade";

describe("the ground's fade", () => {
  it("is opaque around the object and transparent at the ground's nearest edge", () => {
    const fade = groundFade({ xz: [-3, -3, 3, 3] }, [{ xz: [-0.5, -0.4, 0.5, 0.4] }]);
    expect(fade.centre).toEqual([0, 0]);
    expect(fade.end).toBe(3);
    expect(fade.start).toBeGreaterThanOrEqual(2 * Math.hypot(0.5, 0.4) - 1e-12);
    expect(fade.start).toBeLessThan(fade.end);
  });

  it("follows an object off the centre; a large object still leaves a fade", () => {
    const off = groundFade({ xz: [-3, -3, 3, 3] }, [{ xz: [1, 0, 2, 1] }]);
    expect(off.centre).toEqual([1.5, 0.5]);
    expect(off.end).toBe(1.5);
    const big = groundFade({ xz: [-3, -3, 3, 3] }, [{ xz: [-2.5, -2.5, 2.5, 2.5] }]);
    expect(big.start).toBeCloseTo(0.85 * 3);
  });
});
