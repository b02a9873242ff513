import { describe, expect, it } from "vitest";
import { viewPitch } from "../../src/view/plateCamera";

// (tests/plateCamera.test.ts, kept by its owner, has the plate camera's own tests)
describe("viewPitch", () => {
  it("pitch below the horizontal", () => {
    expect(viewPitch([0, 1, 3], [0, 1, 0])).toBeCloseTo(0, 12);
    expect(viewPitch([0, 1, 1], [0, 0, 0])).toBeCloseTo(45, 12);
    expect(viewPitch([0, 0, 0], [3, Math.sqrt(3) * 2, 3 * 0 + Math.sqrt(3)])).toBeCloseTo(-45, 9);
  });
});
