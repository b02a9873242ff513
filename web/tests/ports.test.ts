// The page's ports of Python maths against the numbers the Python gives, read from the file
// that Python writes (tests/fixtures/ports.json, tests/port_fixtures.py; test_port_fixtures.py
// checks the file against the Python). The plate camera's cases are in plateCamera.test.ts.
import { describe, expect, it } from "vitest";
import ports from "../../tests/fixtures/ports.json";
import { srgbToLinear, toDisplay8 } from "../src/colour";
import { groundWithout, lobeTable } from "../src/prt/lights";

const U32 = 2 ** -24; // float32 unit roundoff
const U64 = 2 ** -53;

/** |actual - expected| <= rtol |expected|, and both finite. */
function closeTo(actual: number, expected: number, rtol: number, what: string): void {
  expect(Number.isFinite(actual) && Number.isFinite(expected), what).toBe(true);
  expect(Math.abs(actual - expected), `${what}: ${actual} vs ${expected}`).toBeLessThanOrEqual(rtol * Math.abs(expected));
}

describe("lobeTable is SRBFBasis.evaluate", () => {
  const { sharpness, centres, directions, values } = ports.lobe_table;
  // Same float32 inputs on both sides; the page stores each value as float32 (one rounding,
  // u32), and its float64 dot product and exp differ from numpy's by at most about
  // sharpness * 3 u64 relative before that rounding.
  const rtol = U32 + sharpness * 3 * U64;

  it("every light at every direction, four lights a texel", () => {
    const count = centres.length;
    expect(count * directions.length).toBeGreaterThan(1000);
    const table = lobeTable(new Float32Array(centres.flat()), new Float32Array(directions.flat()), count, sharpness);
    const groups = Math.ceil(count / 4);
    expect(table.length).toBe(groups * 4 * directions.length);
    directions.forEach((_, k) => {
      for (let j = 0; j < count; j++) closeTo(table[k * groups * 4 + j], values[k][j], rtol, `direction ${k}, light ${j}`);
      for (let j = count; j < groups * 4; j++) expect(table[k * groups * 4 + j]).toBe(0);
    });
  });
});

describe("groundWithout is GroundTransfer.radiance's without", () => {
  it("has the fixture's cases", () => expect(ports.ground_without.cases.length).toBe(3));
  it.each(ports.ground_without.cases.map((c) => [c.unoccluded.length, c] as const))("%i lights", (n, c) => {
    const got = groundWithout(new Float32Array(c.unoccluded), new Float32Array(c.coeffs.flat()), c.albedo);
    // n non-negative float64 products summed in another order: at most 2 gamma_(n+2) apart
    for (let ch = 0; ch < 3; ch++) closeTo(got[ch], c.without[ch], 2 * (n + 2) * U64, `channel ${ch}`);
  });
});

describe("colour.ts is io/images.py's sRGB", () => {
  it("srgbToLinear is srgb_to_linear", () => {
    const { encoded, linear } = ports.display;
    encoded.forEach((e, i) => closeTo(srgbToLinear(e), linear[i], 4 * U64, `encoded ${e}`)); // one pow a side
  });

  it("toDisplay8 is to_srgb8, byte for byte", () => {
    for (const { linear, exposure, bytes } of ports.display.display) {
      expect(linear.map((x) => toDisplay8(x, exposure)), `exposure ${exposure}`).toEqual(bytes);
    }
  });
});
