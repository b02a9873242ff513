import { describe, expect, it } from "vitest";
import { FIXED_LOBES_ROW, groundWithout, LIGHT_ROWS, LightTable, lobeTable } from "../../src/prt/lights";

const centres = new Float32Array([1, 0, 0, 0, 1, 0, 0, 0, 1, 0.6, 0.8, 0, 0, -0.6, 0.8]); // 5 unit centres

describe("LightTable", () => {
  it("rows: coefficients, centres, then r, g, b four lights a texel", () => {
    const table = new LightTable(5, 2, centres); // D of 2 texels: room for 8 lights
    const coeffs = new Float32Array(Array.from({ length: 15 }, (_, i) => i + 1));
    table.set(coeffs);
    const data = table.texture.image.data as Float32Array;
    const w = table.width;
    expect(w).toBe(5);
    expect(data.length).toBe(w * LIGHT_ROWS * 4);
    const texel = (row: number, t: number) => Array.from(data.subarray((row * w + t) * 4, (row * w + t) * 4 + 4));
    for (let j = 0; j < 5; j++) {
      expect(texel(0, j).slice(0, 3)).toEqual([3 * j + 1, 3 * j + 2, 3 * j + 3]);
      expect(texel(1, j).slice(0, 3)).toEqual(Array.from(centres.subarray(3 * j, 3 * j + 3)));
    }
    // channel c of lights 4t .. 4t + 3 in texel t of row 2 + c; lights 5 .. 7 are zero
    const light = (j: number, c: number) => (j < 5 ? coeffs[3 * j + c] : 0);
    for (let c = 0; c < 3; c++) {
      expect(texel(2 + c, 0)).toEqual([0, 1, 2, 3].map((j) => light(j, c)));
      expect(texel(2 + c, 1)).toEqual([4, 5, 6, 7].map((j) => light(j, c)));
    }
  });

  it("a vertex's diffuse radiance is the dot of D's texels with the packed rows", () => {
    const table = new LightTable(5, 2, centres);
    const coeffs = new Float32Array([0.5, 1, 2, 0, 0.25, 1, 3, 0, 0, 1, 1, 1, 0.1, 0.2, 0.3]);
    table.set(coeffs);
    const data = table.texture.image.data as Float32Array;
    const D = [0.3, 0.1, 0.05, 0.7, 0.2, 0, 0, 0]; // one vertex's transfer, 2 texels
    for (let c = 0; c < 3; c++) {
      let packed = 0;
      for (let t = 0; t < 2; t++) for (let i = 0; i < 4; i++) packed += D[4 * t + i] * data[((2 + c) * table.width + t) * 4 + i];
      const direct = [0, 1, 2, 3, 4].reduce((s, j) => s + D[j] * coeffs[3 * j + c], 0);
      expect(packed).toBeCloseTo(direct, 6);
    }
  });

  it("row 5: the fixed layer's lobe coefficients q, zero without a layer; the other rows as they were", () => {
    const table = new LightTable(5, 2, centres);
    const coeffs = new Float32Array(Array.from({ length: 15 }, (_, i) => i + 1));
    table.set(coeffs);
    const data = table.texture.image.data as Float32Array;
    const before = data.slice(0, FIXED_LOBES_ROW * table.width * 4);
    const row = () => Array.from(data.subarray(FIXED_LOBES_ROW * table.width * 4));
    expect(row().every((x) => x === 0)).toBe(true);
    const q = new Float32Array(Array.from({ length: 15 }, (_, i) => 0.25 * i));
    table.setFixedLobes(q);
    for (let j = 0; j < 5; j++) expect(row().slice(4 * j, 4 * j + 4)).toEqual([...Array.from(q.subarray(3 * j, 3 * j + 3)), 0]);
    expect(Array.from(data.subarray(0, before.length))).toEqual(Array.from(before));
    table.set(coeffs); // new lights keep q
    expect(row().slice(4, 7)).toEqual(Array.from(q.subarray(3, 6)));
    table.setFixedLobes(null);
    expect(row().every((x) => x === 0)).toBe(true);
    expect(() => table.setFixedLobes(new Float32Array(12))).toThrow(/4 fixed lobe coefficients for a 5-light scene/);
  });

  it("refuses coefficients for another number of lights", () => {
    expect(() => new LightTable(5, 2, centres).set(new Float32Array(12))).toThrow(/4 light coefficients for a 5-light scene/);
  });
});

describe("lobeTable", () => {
  it("G_j(w_k) = exp(s (xi_j . w_k - 1)), four lights a texel", () => {
    const dirs = new Float32Array([1, 0, 0, 0, 0, -1]);
    const s = 8;
    const lobes = lobeTable(centres, dirs, 5, s);
    expect(lobes.length).toBe(2 * 4 * 2); // 2 texels a direction, 2 directions
    expect(lobes[0]).toBeCloseTo(1, 12); // light 0 towards its own centre
    expect(lobes[2]).toBeCloseTo(Math.exp(-s), 6); // light 2 (+z) seen along +x
    expect(lobes[8 + 2]).toBeCloseTo(Math.exp(-2 * s), 9); // light 2 along -z
    expect(lobes[8 + 4]).toBeCloseTo(Math.exp(s * (-0.8 - 1)), 9); // light 4 . (0, 0, -1) = -0.8
    expect(lobes[5]).toBe(0); // no light 5
  });
});

describe("groundWithout", () => {
  it("albedo / pi times the unoccluded row dotted with the lights", () => {
    const row = new Float32Array([1, 2]);
    const coeffs = new Float32Array([1, 0, 0.5, 0.25, 1, 0]);
    const out = groundWithout(row, coeffs, [0.5, 1, 0.2]);
    expect(out[0]).toBeCloseTo((0.5 * (1 + 0.5)) / Math.PI, 12);
    expect(out[1]).toBeCloseTo((1 * 2) / Math.PI, 12);
    expect(out[2]).toBeCloseTo((0.2 * 0.5) / Math.PI, 12);
  });
});
