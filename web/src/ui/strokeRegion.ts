// A stroke's region on the map canvas: where on the sphere it asks for light. A diffuse (or
// shadow) stroke asks along the normals of the vertices it covers, a specular one along
// their mirror directions from the stroke's eye (docs/solver.md). Covered: within the
// stroke's radius of one of its points and facing its eye, as envpaint/strokes.py's
// coverage has it less the occlusion test (the page has no ray caster for it). The
// directions are kept in the environment's frame (a stroke is painted at its own rotation)
// and binned onto a coarse lat-long grid of CELL-sized cells at draw time.

import type { StrokeState } from "../protocol.gen";
import { directionToMap, rotate, rotateBack, type V3 } from "../tools/lightMath";

/** Grid cells across the map (5 degree cells) and down it. */
export const REGION_COLS = 72;
export const REGION_ROWS = 36;
/** At most this many directions are kept a stroke (every k-th covered vertex). */
const MAX_DIRECTIONS = 4000;

/** What the region reads of a stroke. */
export type RegionStroke = Pick<StrokeState, "brush" | "points" | "radius" | "eye" | "rotation">;

/** The directions (environment frame, unit) a stroke asks for light from. */
export function strokeDirections(stroke: RegionStroke, positions: ArrayLike<number>, normals: ArrayLike<number>): V3[] {
  const r = stroke.radius, r2 = r * r, pts = stroke.points;
  if (!pts.length || !(r > 0)) return [];
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (const p of pts) for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], p[k] - r); hi[k] = Math.max(hi[k], p[k] + r); }
  const [ex, ey, ez] = stroke.eye;
  const covered: number[] = [];
  const n = Math.floor(positions.length / 3);
  for (let i = 0; i < n; i++) {
    const x = positions[3 * i], y = positions[3 * i + 1], z = positions[3 * i + 2];
    if (x < lo[0] || x > hi[0] || y < lo[1] || y > hi[1] || z < lo[2] || z > hi[2]) continue;
    const nx = normals[3 * i], ny = normals[3 * i + 1], nz = normals[3 * i + 2];
    if ((ex - x) * nx + (ey - y) * ny + (ez - z) * nz <= 0) continue; // facing away from the eye
    for (const p of pts) {
      const dx = x - p[0], dy = y - p[1], dz = z - p[2];
      if (dx * dx + dy * dy + dz * dz < r2) { covered.push(i); break; }
    }
  }
  const step = Math.max(1, Math.ceil(covered.length / MAX_DIRECTIONS));
  const back = stroke.rotation.some((a) => a !== 0);
  const out: V3[] = [];
  for (let k = 0; k < covered.length; k += step) {
    const i = covered[k];
    const nrm: V3 = [normals[3 * i], normals[3 * i + 1], normals[3 * i + 2]];
    let d = stroke.brush === "specular" ? mirror(nrm, [ex - positions[3 * i], ey - positions[3 * i + 1], ez - positions[3 * i + 2]]) : unit(nrm);
    if (!d) continue;
    if (back) d = rotateBack(stroke.rotation as V3, d); // painted at its rotation: to the environment's frame
    out.push(d);
  }
  return out;
}

/** The grid cells (row-major, REGION_ROWS x REGION_COLS) the directions fall in, each
 * turned by `angles` (environment frame -> world as shown) first. */
export function regionCells(directions: readonly V3[], angles: V3 | null): Uint8Array {
  const cells = new Uint8Array(REGION_ROWS * REGION_COLS);
  const turn = angles && angles.some((a) => a !== 0);
  for (const d of directions) cells[cellOf(turn ? rotate(angles, d) : d)] = 1;
  return cells;
}

/** The cell index of a world direction. */
export function cellOf(d: V3): number {
  const { u, t } = directionToMap(d);
  const col = Math.min(REGION_COLS - 1, Math.floor(u * REGION_COLS));
  const row = Math.min(REGION_ROWS - 1, Math.floor(t * REGION_ROWS));
  return row * REGION_COLS + col;
}

/** The cell under canvas position (x, y) of a width x height canvas. */
export function cellAt(x: number, y: number, width: number, height: number): number {
  let u = x / width;
  u -= Math.floor(u);
  const col = Math.min(REGION_COLS - 1, Math.floor(u * REGION_COLS));
  const row = Math.max(0, Math.min(REGION_ROWS - 1, Math.floor((y / height) * REGION_ROWS)));
  return row * REGION_COLS + col;
}

/** The cells' boundary as canvas segments [x0, y0, x1, y1] (edges between a set cell and an
 * unset one; across the u seam the grid wraps). */
export function regionEdges(cells: Uint8Array, width: number, height: number): [number, number, number, number][] {
  const cw = width / REGION_COLS, ch = height / REGION_ROWS;
  const set = (row: number, col: number) => row >= 0 && row < REGION_ROWS && cells[row * REGION_COLS + ((col + REGION_COLS) % REGION_COLS)] === 1;
  const out: [number, number, number, number][] = [];
  for (let row = 0; row < REGION_ROWS; row++) {
    for (let col = 0; col < REGION_COLS; col++) {
      if (!set(row, col)) continue;
      const x = col * cw, y = row * ch;
      if (!set(row - 1, col)) out.push([x, y, x + cw, y]);
      if (!set(row + 1, col)) out.push([x, y + ch, x + cw, y + ch]);
      if (!set(row, col - 1)) out.push([x, y, x, y + ch]);
      if (!set(row, col + 1)) out.push([x + cw, y, x + cw, y + ch]);
    }
  }
  return out;
}

function unit(v: V3): V3 | null {
  const n = Math.hypot(v[0], v[1], v[2]);
  return n > 1e-12 ? [v[0] / n, v[1] / n, v[2] / n] : null;
}

/** 2 (n.v) n - v of the unit normal and view. */
function mirror(normal: V3, toEye: V3): V3 | null {
  const n = unit(normal), v = unit(toEye);
  if (!n || !v) return null;
  const k = 2 * (n[0] * v[0] + n[1] * v[1] + n[2] * v[2]);
  return unit([k * n[0] - v[0], k * n[1] - v[1], k * n[2] - v[2]]);
}
