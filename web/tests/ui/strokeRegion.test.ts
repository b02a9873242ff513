import { describe, expect, it } from "vitest";
import type { Vec3 } from "../../src/protocol.gen";
import { directionToMap, rotate, type V3 } from "../../src/tools/lightMath";
import { cellAt, cellOf, REGION_COLS, REGION_ROWS, regionCells, regionEdges, strokeDirections } from "../../src/ui/strokeRegion";

/** A unit sphere's vertices on a 10-degree grid: each normal is its position. */
function sphere(): { positions: Float32Array; normals: Float32Array } {
  const p: number[] = [];
  for (let t = 5; t < 180; t += 10) {
    for (let u = 0; u < 360; u += 10) {
      const th = (t * Math.PI) / 180, ph = (u * Math.PI) / 180;
      p.push(Math.sin(th) * Math.sin(ph), Math.cos(th), -Math.sin(th) * Math.cos(ph));
    }
  }
  return { positions: new Float32Array(p), normals: new Float32Array(p) };
}

const angle = (a: V3, b: V3) => (Math.acos(Math.max(-1, Math.min(1, a[0] * b[0] + a[1] * b[1] + a[2] * b[2]))) * 180) / Math.PI;
const { positions, normals } = sphere();
// a point on the sphere at 45 degrees up the +Z side, seen from far along +Z
const P: Vec3 = [0, Math.SQRT1_2, Math.SQRT1_2];
const stroke = { points: [P], radius: 0.2, eye: [0, 0, 50] as Vec3, rotation: [0, 0, 0] as Vec3 };

describe("a stroke's region", () => {
  it("a diffuse stroke asks along its vertices' normals, a specular one along their mirror directions", () => {
    const diffuse = strokeDirections({ ...stroke, brush: "diffuse" }, positions, normals);
    const specular = strokeDirections({ ...stroke, brush: "specular" }, positions, normals);
    expect(diffuse.length).toBeGreaterThan(0);
    expect(specular.length).toBe(diffuse.length);
    for (const d of diffuse) expect(angle(d, P)).toBeLessThan(12); // radius 0.2 ~ 11.5 degrees
    // the mirror of +Z (the eye) about the normal at 45 degrees up: straight up, +Y
    const mean = specular.reduce((m, d) => [m[0] + d[0], m[1] + d[1], m[2] + d[2]] as V3, [0, 0, 0] as V3);
    expect(angle(mean, [0, 1, 0])).toBeLessThan(3);
  });

  it("covers only the vertices facing the stroke's eye", () => {
    const back = strokeDirections({ ...stroke, brush: "diffuse", eye: [0, -50, -50] }, positions, normals);
    expect(back).toEqual([]);
  });

  it("is kept in the environment's frame: a stroke painted under a rotation is turned back", () => {
    const rotation: Vec3 = [0, Math.PI / 2, 0];
    const turned = strokeDirections({ ...stroke, brush: "diffuse", rotation }, positions, normals);
    const plain = strokeDirections({ ...stroke, brush: "diffuse" }, positions, normals);
    expect(angle(turned[0], plain[0])).toBeGreaterThan(45);
    turned.forEach((d, k) => expect(angle(rotate(rotation, d), plain[k])).toBeLessThan(1e-4));
  });

  it("bins its directions into lat-long cells where the canvas draws them", () => {
    const d: V3 = [0, Math.SQRT1_2, Math.SQRT1_2];
    const cells = regionCells([d], null);
    expect(cells.reduce((a, b) => a + b, 0)).toBe(1);
    const { u, t } = directionToMap(d);
    expect(cells[cellAt(u * 720, t * 360, 720, 360)]).toBe(1); // the canvas point of the direction
    expect(cellOf(d)).toBe(cellAt(u * 200, t * 100, 200, 100));
    // turned by the rotation shown: a quarter turn about +Y moves it a quarter of the width
    const turned = regionCells([d], [0, Math.PI / 2, 0]);
    const k = turned.indexOf(1);
    expect(Math.abs((k % REGION_COLS) - (cellOf(d) % REGION_COLS))).toBe(REGION_COLS / 4);
  });

  it("outlines a block of cells by its outer edges, wrapping across the seam", () => {
    const cells = new Uint8Array(REGION_ROWS * REGION_COLS);
    cells[10 * REGION_COLS + 0] = cells[10 * REGION_COLS + REGION_COLS - 1] = 1; // either side of the seam
    const edges = regionEdges(cells, REGION_COLS, REGION_ROWS); // one px a cell
    expect(edges.length).toBe(6); // each: top, bottom and its outer side; the seam edge is inside
    expect(edges.some(([x0, , x1]) => x0 === 0 && x1 === 0)).toBe(false);
  });
});
