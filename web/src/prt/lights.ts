// The lights as the shaders read them: one RGBA32F texture of LIGHT_ROWS rows. Row 0 holds
// light j's coefficients (rgb) at texel j, row 1 its lobe centre; rows 2, 3 and 4 hold the
// r, g and b coefficients four lights a texel (texel t: lights 4t .. 4t + 3), the packing of
// the diffuse transfer D, so that a vertex's diffuse radiance is a sum of dot products.
// Row 5 holds the fixed layer's lobe coefficients q at texel j (zero without a layer): the
// lobes' direct glossy light is shaded with row 0 - prtFixedWeight row 5 (radiance.glsl).

import * as THREE from "three";
import { dataTexture } from "./data";

export const LIGHT_ROWS = 6;
/** The row of the fixed layer's lobe coefficients q. */
export const FIXED_LOBES_ROW = 5;

export class LightTable {
  /** Texels a row: enough for every light, and for every texel of D. */
  readonly width: number;
  readonly texture: THREE.DataTexture;
  private readonly data: Float32Array;

  /** `count` lights with their unit lobe centres (flat (count, 3)); D has `texels` texels a vertex. */
  constructor(readonly count: number, private readonly texels: number, centres: Float32Array) {
    this.width = Math.max(count, texels);
    this.data = new Float32Array(this.width * LIGHT_ROWS * 4);
    for (let j = 0; j < count; j++) this.data.set(centres.subarray(3 * j, 3 * j + 3), (this.width + j) * 4);
    this.texture = dataTexture(this.data, this.width, LIGHT_ROWS, THREE.RGBAFormat, THREE.FloatType);
  }

  /** New coefficients, flat (count, 3). */
  set(coeffs: Float32Array): void {
    const { count, data } = this;
    if (coeffs.length !== count * 3) throw new Error(`PRT: ${coeffs.length / 3} light coefficients for a ${count}-light scene`);
    for (let j = 0; j < count; j++) {
      data.set(coeffs.subarray(3 * j, 3 * j + 3), 4 * j);
      for (let c = 0; c < 3; c++) data[this.packed(c, j)] = coeffs[3 * j + c];
    }
    for (let j = count; j < 4 * this.texels; j++) for (let c = 0; c < 3; c++) data[this.packed(c, j)] = 0;
    this.texture.needsUpdate = true;
  }

  /** The fixed layer's lobe coefficients q, flat (count, 3); null: zeros (no layer). */
  setFixedLobes(lobes: Float32Array | null): void {
    const { count, data, width } = this;
    if (lobes && lobes.length !== count * 3) throw new Error(`PRT: ${lobes.length / 3} fixed lobe coefficients for a ${count}-light scene`);
    const row = FIXED_LOBES_ROW * width * 4;
    data.fill(0, row, row + width * 4);
    for (let j = 0; lobes && j < count; j++) data.set(lobes.subarray(3 * j, 3 * j + 3), row + 4 * j);
    this.texture.needsUpdate = true;
  }

  /** Index in the data of light j's channel c in the packed rows. */
  private packed(c: number, j: number): number {
    return ((2 + c) * this.width + (j >> 2)) * 4 + (j & 3);
  }

  dispose(): void {
    this.texture.dispose();
  }
}

/** G_j(w_k) = exp(sharpness (xi_j . w_k - 1)) for every light j and direction k, four lights a
 * texel: texel (t, k) holds lights 4t .. 4t + 3 (flat, `ceil(count / 4)` texels a row). */
export function lobeTable(centres: Float32Array, directions: Float32Array, count: number, sharpness: number): Float32Array {
  const groups = Math.ceil(count / 4);
  const nDirections = directions.length / 3;
  const lobes = new Float32Array(groups * 4 * nDirections);
  for (let k = 0; k < nDirections; k++) {
    for (let j = 0; j < count; j++) {
      const c = centres[3 * j] * directions[3 * k] + centres[3 * j + 1] * directions[3 * k + 1] + centres[3 * j + 2] * directions[3 * k + 2];
      lobes[k * groups * 4 + j] = Math.exp(sharpness * (c - 1));
    }
  }
  return lobes;
}

/** The ground's radiance without the object: albedo / pi * sum_j unoccluded_j l_j (rgb), the
 * diffuse formula on the ground's unoccluded transfer row. */
export function groundWithout(unoccluded: Float32Array, coeffs: Float32Array, albedo: ArrayLike<number>): [number, number, number] {
  const sum = [0, 0, 0];
  for (let j = 0; j < unoccluded.length; j++) for (let c = 0; c < 3; c++) sum[c] += unoccluded[j] * coeffs[3 * j + c];
  return [0, 1, 2].map((c) => (sum[c] * albedo[c]) / Math.PI) as [number, number, number];
}
