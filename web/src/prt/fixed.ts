// The base HDRI's fixed layer as the PRT pass reads it (a 'fixed' frame, envpaint/viewport/
// fixed.py; docs/viewport.md, "The fixed layer"): per-vertex diffuse radiance and irradiance
// as vertex attributes, per glossy object its blurred maps (RGBA16F) and albedo table, and
// the light-sampled peaks (directions, power, each vertex's blocked bits) its sampled
// components add; the lobe coefficients q its maps already hold (the lobes' direct glossy
// light is shaded with L - q, lights.ts row 5); B's power nearest each precompute
// direction, which weighs a narrow component's visible fraction. Shown while the displayed lights' rotation
// is the one the layer was shaded at.

import * as THREE from "three";
import { type ArrayInput, arrayView, dataTexture } from "./data";
import type { PrtFixed, PrtFixedObject } from "../protocol.gen";

export type { PrtFixed, PrtFixedObject } from "../protocol.gen";

/** The 'fixed' frame's data version this page reads (envpaint/viewport/fixed.py VERSION). */
export const FIXED_VERSION = 4;
/** Words a row of the peaks' blocked-bits texture (radiance.glsl's fixedPeaks). */
export const PEAK_ROW = 4096;

/** A glossy object's fixed uniforms: per component its map's first row (-1 broad or
 * unused), one map's size. */
export interface FixedObjectValues {
  mapY: [number, number, number, number];
  size: [number, number];
  maps: Uint16Array;
  mapRows: number;
  albedo: Float32Array;
  bins: number;
  /** 1 per component that light-samples the peaks, and the BRDF level it uses. */
  sampled: [number, number, number, number];
  level: number;
  /** 1 per component by filtered importance sampling (its map the first of its levels),
   * and its GGX alpha, samples, levels and footprint (all 0 without). */
  filtered: [number, number, number, number];
  fis: [number, number, number, number];
}

/** The peaks as textures' data: (count, 2) RGBA32F directions over power, and the
 * vertices' blocked words, `words` a vertex, PEAK_ROW a row (zero padded). */
export interface FixedPeaks {
  count: number;
  words: number;
  table: Float32Array;
  blocked: Uint32Array;
  rows: number;
}

/** The same rotation (the lighting frame's and the fixed frame's `rotation`). */
export function sameRotation(a: ArrayLike<number> | null | undefined, b: ArrayLike<number> | null | undefined): boolean {
  if (!a || !b || a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (Math.abs(a[i] - b[i]) > 1e-9) return false;
  return true;
}

/** The uniforms' values for one object of a fixed frame (null: no fixed glossy part). */
export function fixedObjectValues(obj: PrtFixedObject | null, bins: number,
  get: (name: string) => ArrayBufferView): FixedObjectValues | null {
  if (!obj) return null;
  const { width, height, components } = obj;
  const maps = get(obj.glossyArray) as Uint16Array;
  const albedo = get(obj.albedoArray) as Float32Array;
  if (!(maps instanceof Uint16Array) || maps.length % (width * height * 4) !== 0) throw new Error(`PRT: fixed maps '${obj.glossyArray}' are not ${width}x${height} RGBA half floats`);
  if (!(albedo instanceof Float32Array) || albedo.length !== bins * 4) throw new Error(`PRT: fixed albedo '${obj.albedoArray}' is not ${bins} RGBA floats`);
  const mapRows = maps.length / (width * 4);
  const mapY: [number, number, number, number] = [-1, -1, -1, -1];
  components.forEach((c, p) => {
    if (c.map >= 0 && (c.map + 1) * height > mapRows) throw new Error(`PRT: fixed map ${c.map} of '${obj.glossyArray}' is missing`);
    mapY[p] = c.map >= 0 ? c.map * height : -1;
  });
  const sampled: [number, number, number, number] = [0, 0, 0, 0];
  if (obj.sampled.length !== components.length) throw new Error(`PRT: fixed object '${obj.glossyArray}' has ${obj.sampled.length} sampled flags for ${components.length} components`);
  obj.sampled.forEach((s, p) => { sampled[p] = s ? 1 : 0; });
  const filtered: [number, number, number, number] = [0, 0, 0, 0];
  let fis: [number, number, number, number] = [0, 0, 0, 0];
  const f = obj.filtered;
  if (f) {
    if (f.components.length !== components.length) throw new Error(`PRT: fixed object '${obj.glossyArray}' has ${f.components.length} filtered flags for ${components.length} components`);
    f.components.forEach((on, p) => {
      if (on && (components[p].map < 0 || (components[p].map + f.levels) * height > mapRows)) throw new Error(`PRT: the levels of fixed map ${components[p].map} of '${obj.glossyArray}' are missing`);
      filtered[p] = on ? 1 : 0;
    });
    fis = [f.alpha, f.samples, f.levels, f.footprint];
  }
  return { mapY, size: [width, height], maps, mapRows, albedo, bins, sampled, level: obj.level, filtered, fis };
}

/** The peaks' texture data of a fixed frame (null: none), checked against its meta. */
export function fixedPeaks(meta: PrtFixed, get: (name: string) => ArrayBufferView): FixedPeaks | null {
  const p = meta.peaks;
  if (!p) return null;
  const table = get(p.directionsArray) as Float32Array;
  const words = get(p.blockedArray) as Uint32Array;
  if (p.words !== Math.ceil(p.count / 32)) throw new Error(`PRT: ${p.count} fixed peaks in ${p.words} words a vertex`);
  if (!(table instanceof Float32Array) || table.length !== p.count * 8) throw new Error(`PRT: fixed peaks '${p.directionsArray}' are not 2 x ${p.count} RGBA floats`);
  if (!(words instanceof Uint32Array) || words.length !== meta.vertices * p.words) throw new Error(`PRT: fixed peak bits '${p.blockedArray}' are not ${meta.vertices} x ${p.words} words`);
  const rows = Math.max(1, Math.ceil(words.length / PEAK_ROW));
  const blocked = new Uint32Array(rows * PEAK_ROW);
  blocked.set(words);
  return { count: p.count, words: p.words, table, blocked, rows };
}

/** The ground's shadow flags with the fixed layer's own shadow (either one). */
export function combinedShadowed(base: Uint8Array, fixed: Uint8Array | null): Uint8Array {
  if (!fixed) return base.slice();
  return base.map((b, i) => (b || fixed[i] ? 1 : 0));
}

/** Placeholder textures for a pass compiled before any fixed frame (read only when shown). */
export function emptyFixedTextures(): Record<"maps" | "albedo" | "peaks" | "peakBlocked" | "power", THREE.DataTexture> {
  return {
    power: dataTexture(new Float32Array(4 * 2), 1, 2, THREE.RGBAFormat, THREE.FloatType),
    maps: dataTexture(new Uint16Array(4 * 2), 1, 2, THREE.RGBAFormat, THREE.HalfFloatType),
    albedo: dataTexture(new Float32Array(4 * 2), 2, 1, THREE.RGBAFormat, THREE.FloatType),
    peaks: dataTexture(new Float32Array(4 * 2), 1, 2, THREE.RGBAFormat, THREE.FloatType),
    peakBlocked: dataTexture(new Uint32Array(1), 1, 1, THREE.RedIntegerFormat, THREE.UnsignedIntType, "R32UI"),
  };
}

/** The scene's fixed layer: the per-vertex buffers the passes' attributes view. */
export class FixedLayer {
  readonly diffuse: Float32Array;
  readonly irradiance: Float32Array;
  meta: PrtFixed | null = null;
  rotation: number[] | null = null;
  shadowed: Uint8Array | null = null;
  peaks: FixedPeaks | null = null;
  /** q, flat (lights, 3): the lobes' share of the base the maps hold (null: no layer). */
  lobes: Float32Array | null = null;
  /** (2, 2K) RGBA: B's power nearest each direction, row 1 without the peaks (null: none). */
  directionPower: Float32Array | null = null;

  constructor(readonly vertices: number) {
    this.diffuse = new Float32Array(vertices * 3);
    this.irradiance = new Float32Array(vertices * 3);
  }

  /** A fixed frame's meta (null: none) and arrays; returns each object's values. */
  load(meta: PrtFixed | null, rotation: number[], arrays: Record<string, ArrayInput>): (FixedObjectValues | null)[] {
    const get = (name: string): ArrayBufferView => {
      if (!(name in arrays)) throw new Error(`PRT: the fixed frame has no array '${name}'`);
      return arrayView(arrays[name]);
    };
    if (meta && meta.version !== FIXED_VERSION) throw new Error(`PRT: unsupported fixed layer version ${String(meta.version)}`);
    if (meta && meta.vertices !== this.vertices) throw new Error(`PRT: a fixed layer of ${meta.vertices} vertices for a ${this.vertices}-vertex scene`);
    const values = meta ? meta.objects.map((o) => fixedObjectValues(o, meta.albedoBins, get)) : [];
    const diffuse = meta ? (get("fixedDiffuse") as Float32Array) : null;
    const irradiance = meta ? (get("fixedIrradiance") as Float32Array) : null;
    for (const [a, what] of [[diffuse, "fixedDiffuse"], [irradiance, "fixedIrradiance"]] as const) {
      if (a && a.length !== this.vertices * 3) throw new Error(`PRT: ${what} has ${a.length / 3} vertices for ${this.vertices}`);
    }
    this.diffuse.set(diffuse ?? new Float32Array(this.vertices * 3));
    this.irradiance.set(irradiance ?? new Float32Array(this.vertices * 3));
    this.peaks = meta ? fixedPeaks(meta, get) : null;
    const lobes = meta ? get("fixedLobes") : null;
    if (lobes && !(lobes instanceof Float32Array)) throw new Error("PRT: fixedLobes is not float32");
    this.lobes = lobes;
    const power = meta ? get("fixedDirectionPower") : null;
    if (power && !(power instanceof Float32Array && power.length % 8 === 0)) throw new Error("PRT: fixedDirectionPower is not 2 rows of RGBA floats");
    this.directionPower = power;
    this.shadowed = meta && "fixedShadowed" in arrays ? (get("fixedShadowed") as Uint8Array) : null;
    this.meta = meta;
    this.rotation = meta ? [...rotation] : null;
    return values;
  }
}
