// The fixed layer's inputs to the PRT pass (src/prt/fixed.ts): what a 'fixed' frame
// (envpaint/viewport/fixed.py) becomes in the shader's uniforms and attribute buffers.
import { describe, expect, it } from "vitest";
import { combinedShadowed, FixedLayer, fixedObjectValues, fixedPeaks, PEAK_ROW, sameRotation, type PrtFixed } from "../../src/prt/fixed";

const bins = 4;
const width = 4, height = 3;

function frame(vertices: number) {
  const meta: PrtFixed = {
    version: 4, vertices, albedoBins: bins, groundWithout: [0.1, 0.2, 0.3], peaks: null,
    objects: [{ glossyArray: "fixedGlossy.0", albedoArray: "fixedAlbedo.0", width, height,
      level: 1, sampled: [true, false, false], components: [{ map: 0 }, { map: 1 }, { map: -1 }] }, null],
  };
  const arrays = {
    fixedDiffuse: Float32Array.from({ length: vertices * 3 }, (_, i) => i / 10),
    fixedIrradiance: Float32Array.from({ length: vertices * 3 }, (_, i) => 1 + i),
    fixedShadowed: Uint8Array.from({ length: vertices }, (_, i) => i % 2),
    fixedLobes: Float32Array.from({ length: 2 * 3 }, (_, i) => 0.5 + i),
    fixedDirectionPower: Float32Array.from({ length: 2 * 6 * 4 }, (_, i) => i),
    "fixedGlossy.0": new Uint16Array(2 * height * width * 4),
    "fixedAlbedo.0": new Float32Array(bins * 4),
  };
  return { meta, arrays };
}

describe("fixedObjectValues", () => {
  it("each component's map row (its index times the map height), -1 broad and unused", () => {
    const { meta, arrays } = frame(5);
    const v = fixedObjectValues(meta.objects[0], bins, (n) => arrays[n as keyof typeof arrays])!;
    expect(v.mapY).toEqual([0, height, -1, -1]);
    expect(v.size).toEqual([width, height]);
    expect(v.mapRows).toBe(2 * height);
    expect(v.sampled).toEqual([1, 0, 0, 0]);
    expect(v.level).toBe(1);
    expect(fixedObjectValues(null, bins, () => new Float32Array())).toBeNull();
  });

  it("refuses maps of another size, a missing map and an albedo table of other bins", () => {
    const { meta, arrays } = frame(5);
    const get = (over: Record<string, ArrayBufferView>) => (n: string) => ({ ...arrays, ...over })[n] as ArrayBufferView;
    expect(() => fixedObjectValues(meta.objects[0], bins, get({ "fixedGlossy.0": new Uint16Array(7) }))).toThrow(/not 4x3 RGBA half floats/);
    expect(() => fixedObjectValues(meta.objects[0], bins, get({ "fixedGlossy.0": new Uint16Array(height * width * 4) }))).toThrow(/fixed map 1 .* is missing/);
    expect(() => fixedObjectValues(meta.objects[0], 8, get({}))).toThrow(/not 8 RGBA floats/);
  });
});

describe("FixedLayer", () => {
  it("fills the attribute buffers from the frame, and zeroes them for no base", () => {
    const layer = new FixedLayer(5);
    const { meta, arrays } = frame(5);
    const values = layer.load(meta, [0, 0.5, 0], arrays);
    expect(values.length).toBe(2);
    expect(values[1]).toBeNull();
    expect(Array.from(layer.diffuse)).toEqual(Array.from(arrays.fixedDiffuse));
    expect(Array.from(layer.irradiance)).toEqual(Array.from(arrays.fixedIrradiance));
    expect(layer.rotation).toEqual([0, 0.5, 0]);
    expect(Array.from(layer.lobes!)).toEqual(Array.from(arrays.fixedLobes));
    expect(Array.from(layer.directionPower!)).toEqual(Array.from(arrays.fixedDirectionPower));
    expect(layer.load(null, [0, 0, 0], {})).toEqual([]);
    expect(layer.lobes).toBeNull();
    expect(layer.directionPower).toBeNull();
    expect(layer.diffuse.every((x) => x === 0) && layer.irradiance.every((x) => x === 0)).toBe(true);
    expect(layer.meta).toBeNull();
    expect(layer.rotation).toBeNull();
  });

  it("refuses a layer of another data version", () => {
    const { meta, arrays } = frame(5);
    expect(() => new FixedLayer(5).load({ ...meta, version: 1 as 4 }, [0, 0, 0], arrays)).toThrow(/fixed layer version 1/);
  });

  it("refuses a layer without its lobe coefficients, or of another type", () => {
    const { meta, arrays } = frame(5);
    const { fixedLobes: _, ...rest } = arrays;
    expect(() => new FixedLayer(5).load(meta, [0, 0, 0], rest)).toThrow(/no array 'fixedLobes'/);
    expect(() => new FixedLayer(5).load(meta, [0, 0, 0], { ...arrays, fixedLobes: new Uint16Array(6) })).toThrow(/fixedLobes is not float32/);
    expect(() => new FixedLayer(5).load(meta, [0, 0, 0], { ...arrays, fixedDirectionPower: new Float32Array(12) })).toThrow(/fixedDirectionPower is not 2 rows/);
  });

  it("refuses a layer of another scene", () => {
    const { meta, arrays } = frame(5);
    expect(() => new FixedLayer(6).load(meta, [0, 0, 0], arrays)).toThrow(/5 vertices for a 6-vertex scene/);
  });
});

describe("when the layer shows", () => {
  it("at the lights' rotation only (hidden during a drag, until the release's layer)", () => {
    expect(sameRotation([0, 0.5, 0], [0, 0.5, 0])).toBe(true);
    expect(sameRotation([0, 0.5, 0], [0, 0.5 + 1e-6, 0])).toBe(false);
    expect(sameRotation(null, [0, 0, 0])).toBe(false);
    expect(sameRotation([0, 0, 0], undefined)).toBe(false);
  });

  it("the ground is shadowed where either the scene frame or the layer says so", () => {
    const base = Uint8Array.from([0, 1, 0, 1]);
    expect(Array.from(combinedShadowed(base, Uint8Array.from([0, 0, 1, 1])))).toEqual([0, 1, 1, 1]);
    const copy = combinedShadowed(base, null);
    expect(Array.from(copy)).toEqual([0, 1, 0, 1]);
    expect(copy).not.toBe(base);
  });
});

describe("fixedPeaks", () => {
  const peaksFrame = (vertices: number, count: number) => {
    const { meta, arrays } = frame(vertices);
    const words = Math.ceil(count / 32);
    return {
      meta: { ...meta, peaks: { count, words, directionsArray: "fixedPeaks", blockedArray: "fixedPeakBlocked" } },
      arrays: { ...arrays, fixedPeaks: Float32Array.from({ length: count * 8 }, (_, i) => i),
        fixedPeakBlocked: Uint32Array.from({ length: vertices * words }, (_, i) => i + 1) } as Record<string, ArrayBufferView>,
    };
  };

  it("the table as sent and the vertices' words padded to whole rows", () => {
    const { meta, arrays } = peaksFrame(5, 40);
    const p = fixedPeaks(meta, (n) => arrays[n])!;
    expect([p.count, p.words, p.rows]).toEqual([40, 2, 1]);
    expect(p.table).toBe(arrays.fixedPeaks);
    expect(p.blocked.length).toBe(PEAK_ROW);
    expect(Array.from(p.blocked.subarray(0, 11))).toEqual([1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 0]);
    const layer = new FixedLayer(5);
    layer.load(meta, [0, 0, 0], arrays);
    expect(layer.peaks?.count).toBe(40);
    layer.load(frame(5).meta, [0, 0, 0], frame(5).arrays);
    expect(layer.peaks).toBeNull();
  });

  it("refuses peaks whose arrays do not match the meta", () => {
    const { meta, arrays } = peaksFrame(5, 40);
    const get = (over: Record<string, ArrayBufferView>) => (n: string) => ({ ...arrays, ...over })[n];
    expect(() => fixedPeaks(meta, get({ fixedPeaks: new Float32Array(8) }))).toThrow(/not 2 x 40 RGBA floats/);
    expect(() => fixedPeaks(meta, get({ fixedPeakBlocked: new Uint32Array(5) }))).toThrow(/not 5 x 2 words/);
    expect(() => fixedPeaks({ ...meta, peaks: { ...meta.peaks, words: 1 } }, get({}))).toThrow(/40 fixed peaks in 1 words/);
  });

  it("refuses sampled flags that do not match the components", () => {
    const { meta, arrays } = frame(5);
    const obj = { ...meta.objects[0]!, sampled: [true] as [boolean] };
    expect(() => fixedObjectValues(obj, bins, (n) => arrays[n as keyof typeof arrays])).toThrow(/1 sampled flags for 3 components/);
  });
});
