import { describe, expect, it } from "vitest";
import { toneMap } from "../../src/ui/environment";
import { toDisplay8 } from "../../src/colour";

describe("environment preview", () => {
  it("tone-maps each pixel with exposure and sRGB, row 0 first", () => {
    const env = new Float32Array([0.5, 0.25, 0, 2, 1, 0.125]); // 1 x 2 x 3
    const out = new Uint8ClampedArray(8);
    toneMap(env, 2, 1, -1, out);
    expect(Array.from(out)).toEqual([toDisplay8(0.5, -1), toDisplay8(0.25, -1), 0, 255, 255, toDisplay8(1, -1), toDisplay8(0.125, -1), 255]);
  });
});
