import { describe, expect, it } from "vitest";
import { colourWithIntensity, hexToLinear, hexToSrgb, linearToHex, linearToSrgb, splitHdr, srgbToHex, srgbToLinear, toDisplay8 } from "../src/colour";

describe("sRGB transfer (IEC 61966-2-1)", () => {
  it("matches the standard's values", () => {
    expect(srgbToLinear(0)).toBe(0);
    expect(srgbToLinear(1)).toBeCloseTo(1, 12);
    expect(srgbToLinear(0.5)).toBeCloseTo(0.214041140, 8);
    expect(srgbToLinear(0.04045)).toBeCloseTo(0.04045 / 12.92, 12); // linear segment
    expect(linearToSrgb(0.0031308)).toBeCloseTo(0.04045, 5); // the two segments meet
    expect(linearToSrgb(0.18)).toBeCloseTo(0.461356, 5);
  });

  it("round-trips and clamps", () => {
    for (let k = 0; k <= 100; k++) expect(linearToSrgb(srgbToLinear(k / 100))).toBeCloseTo(k / 100, 10);
    expect(linearToSrgb(4)).toBe(1);
    expect(linearToSrgb(-1)).toBe(0);
  });
});

describe("hex colours", () => {
  it("parses #rrggbb, rrggbb and #rgb", () => {
    expect(hexToSrgb("#ff8000")).toEqual([1, 128 / 255, 0]);
    expect(hexToSrgb("ff8000")).toEqual([1, 128 / 255, 0]);
    expect(hexToSrgb("#f80")).toEqual([1, 136 / 255, 0]);
    expect(() => hexToSrgb("#12345")).toThrow(/not a colour/);
    expect(srgbToHex([1, 128 / 255, 0])).toBe("#ff8000");
  });

  it("every 8-bit hex survives linear and back", () => {
    for (let v = 0; v < 256; v++) {
      const hex = "#" + v.toString(16).padStart(2, "0").repeat(3);
      expect(linearToHex(hexToLinear(hex))).toBe(hex);
    }
  });
});

describe("colour x intensity", () => {
  it("is linear(hex) times intensity", () => {
    const [r, g, b] = colourWithIntensity("#4080ff", 2.5);
    expect(r).toBeCloseTo(srgbToLinear(0x40 / 255) * 2.5, 12);
    expect(g).toBeCloseTo(srgbToLinear(0x80 / 255) * 2.5, 12);
    expect(b).toBeCloseTo(2.5, 12);
    expect(() => colourWithIntensity("#ffffff", -1)).toThrow(/intensity/);
    expect(() => colourWithIntensity("#ffffff", Number.NaN)).toThrow(/intensity/);
  });

  it("splitHdr inverts it: intensity is the peak above 1, the hex carries the hue", () => {
    const colour: [number, number, number] = [6, 3, 1.5];
    const { hex, intensity } = splitHdr(colour);
    expect(intensity).toBe(6);
    const back = colourWithIntensity(hex, intensity);
    back.forEach((c, k) => expect(Math.abs(c - colour[k]) / colour[k]).toBeLessThan(0.01)); // 8-bit hex
    expect(splitHdr([0.2, 0.5, 0.1]).intensity).toBe(1);
    expect(splitHdr([0.2, 0.5, 0.1]).hex).toBe(linearToHex([0.2, 0.5, 0.1]));
  });
});

describe("display and sampling", () => {
  it("toDisplay8 applies exposure in stops, then clips and encodes", () => {
    expect(toDisplay8(0.25, 2)).toBe(255);
    expect(toDisplay8(0.5, -1)).toBe(Math.round(linearToSrgb(0.25) * 255));
    expect(toDisplay8(10, 0)).toBe(255);
  });
});
