import { describe, expect, it } from "vitest";
import {
  canvasToMap, contains, directionToMap, halfExtents, imageRows, lightFrame, mapToCanvas, mapToDirection, normalise, outline,
  placedDirection, polylines, reflectedDirection, RIM_GRAZING, rimDirection, rotate, rotateBack, type LightGeometry, type V3,
} from "../../src/tools/lightMath";

const dot = (a: V3, b: V3) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const angle = (a: V3, b: V3) => Math.acos(Math.max(-1, Math.min(1, dot(normalise(a), normalise(b)))));
/** A seeded generator, so a failure repeats. */
function random(seed: number): () => number {
  let s = seed;
  return () => { s = (s * 1664525 + 1013904223) % 4294967296; return s / 4294967296; };
}
function directions(n: number, seed = 7): [number, number, number][] {
  const r = random(seed);
  return Array.from({ length: n }, () => {
    const z = 2 * r() - 1, phi = 2 * Math.PI * r(), s = Math.sqrt(1 - z * z);
    return [s * Math.cos(phi), z, s * Math.sin(phi)] as [number, number, number];
  });
}
const light = (over: Partial<LightGeometry> = {}): LightGeometry =>
  ({ shape: "rectangle", centre: [0, 0, 1], size: (40 * Math.PI) / 180, aspect: 0.5, rotation: 0, ...over });

describe("direction <-> map position (Mitsuba layout)", () => {
  it("puts -Z at the left edge, +X a quarter in, +Z at the centre, -X three quarters, +Y on top", () => {
    const at = (d: V3) => directionToMap(d);
    expect(at([0, 0, -1]).u).toBeCloseTo(0, 12);
    expect(at([1, 0, 0]).u).toBeCloseTo(0.25, 12);
    expect(at([0, 0, 1]).u).toBeCloseTo(0.5, 12);
    expect(at([-1, 0, 0]).u).toBeCloseTo(0.75, 12);
    expect(at([1, 0, 0]).t).toBeCloseTo(0.5, 12);
    expect(at([0, 1, 0]).t).toBe(0);
    expect(at([0, -1, 0]).t).toBe(1);
  });

  it("map -> direction -> map and direction -> map -> direction are the identity", () => {
    for (const d of directions(500)) {
      const { u, t } = directionToMap(d);
      expect(u).toBeGreaterThanOrEqual(0);
      expect(u).toBeLessThan(1);
      expect(angle(mapToDirection(u, t), d)).toBeLessThan(1e-7);
    }
    const r = random(3);
    for (let k = 0; k < 500; k++) {
      const u = r(), t = 0.001 + 0.998 * r();
      const back = directionToMap(mapToDirection(u, t));
      expect(Math.abs(((back.u - u + 1.5) % 1) - 0.5)).toBeLessThan(1e-9);
      expect(back.t).toBeCloseTo(t, 9);
    }
  });

  it("canvas position <-> map wraps u and clamps t", () => {
    const [x, y] = mapToCanvas(0.3, 0.6, 400, 200);
    expect(canvasToMap(x, y, 400, 200)).toEqual({ u: expect.closeTo(0.3, 12), t: expect.closeTo(0.6, 12) });
    expect(canvasToMap(-40, -5, 400, 200)).toEqual({ u: expect.closeTo(0.9, 12), t: 0 });
    expect(canvasToMap(440, 260, 400, 200)).toEqual({ u: expect.closeTo(0.1, 12), t: 1 });
  });

  it("draws the env image so that every pixel's centre lands where its direction maps", () => {
    const cols = 16, rows = 9, w = 320, hgt = 160;
    const band = imageRows(rows, hgt);
    for (let j = 0; j < rows; j++) {
      for (let i = 0; i < cols; i++) {
        // pixel (i, j) of a Mitsuba map looks along d(u, t), u = (i + 0.5) / W, t = j / (H - 1)
        const u = (i + 0.5) / cols, t = j / (rows - 1);
        const theta = Math.PI * t, phi = 2 * Math.PI * u;
        const d: V3 = [Math.sin(phi) * Math.sin(theta), Math.cos(theta), -Math.cos(phi) * Math.sin(theta)];
        const m = directionToMap(d);
        const [x, y] = mapToCanvas(j === 0 || j === rows - 1 ? u : m.u, m.t, w, hgt); // u is arbitrary at the poles
        expect(x).toBeCloseTo(((i + 0.5) / cols) * w, 6);
        expect(y).toBeCloseTo(band.top + ((j + 0.5) / rows) * band.height, 6);
      }
    }
  });
});

describe("the seam", () => {
  it("directions a hair either side of -Z land at both edges", () => {
    expect(directionToMap([1e-6, 0, -1]).u).toBeLessThan(1e-6);
    expect(directionToMap([-1e-6, 0, -1]).u).toBeGreaterThan(1 - 1e-6);
    expect(directionToMap([-1e-6, 0, -1]).u).toBeLessThan(1);
  });

  it("a light across the seam is drawn as two pieces, one at each edge; elsewhere one closed loop", () => {
    const w = 400, hgt = 200;
    const across = polylines(outline(light({ centre: [0, 0.2, -1] })), w, hgt);
    expect(across).toHaveLength(2);
    const sides = across.map((l) => l.every(([x]) => x < w / 2) ? "left" : l.every(([x]) => x > w / 2) ? "right" : "both");
    expect(sides.sort()).toEqual(["left", "right"]);
    const inside = polylines(outline(light({ centre: [0.3, 0.2, 1] })), w, hgt);
    expect(inside).toHaveLength(1);
    expect(inside[0][0]).toEqual(inside[0][inside[0].length - 1]);
    for (const l of [...across, ...inside]) {
      for (let k = 1; k < l.length; k++) expect(Math.abs(l[k][0] - l[k - 1][0])).toBeLessThan(w / 4);
    }
    expect(across.reduce((n, l) => n + l.length, 0)).toBe(outline(light()).length); // every point, once
  });
});

describe("a light's outline and frame (envpaint/lights/shapes.py)", () => {
  it("e1 runs along the horizon towards increasing u and e2 up; a pole takes e1 = -X", () => {
    const { e1, e2 } = lightFrame([0, 0, 1], 0);
    expect(e1[1]).toBeCloseTo(0, 12);
    expect(directionToMap([0.01 * e1[0], 0, 1]).u).toBeGreaterThan(0.5);
    expect(e2).toEqual([expect.closeTo(0, 12), expect.closeTo(1, 12), expect.closeTo(0, 12)]);
    expect(lightFrame([0, 1, 0], 0).e1).toEqual([-1, 0, 0]);
  });

  it("a rectangle spans size across and aspect x that up, its edges at the half-angles", () => {
    const l = light({ centre: normalise([0.4, 0.3, 0.8]), rotation: 0.7 });
    const { e1, e2 } = lightFrame(l.centre, l.rotation);
    const [a, b] = halfExtents(l);
    const pts = outline(l, 64);
    const gx = pts.map((d) => dot(d, e1) / dot(d, l.centre)), gy = pts.map((d) => dot(d, e2) / dot(d, l.centre));
    expect(Math.max(...gx.map(Math.abs))).toBeCloseTo(a, 9);
    expect(Math.max(...gy.map(Math.abs))).toBeCloseTo(b, 9);
    expect(pts.every((_, k) => Math.abs(Math.abs(gx[k]) - a) < 1e-9 || Math.abs(Math.abs(gy[k]) - b) < 1e-9)).toBe(true);
    // the middle of a width edge is size / 2 from the centre
    expect(angle(pts[0], l.centre)).toBeCloseTo(l.size / 2, 9);
  });

  it("contains the inside and not the outside, disc and rectangle", () => {
    for (const shape of ["rectangle", "disc"] as const) {
      const l = light({ shape, centre: normalise([-0.5, 0.5, 0.2]), rotation: -0.4 });
      expect(contains(l, l.centre)).toBe(true);
      expect(contains(l, [-l.centre[0], -l.centre[1], -l.centre[2]])).toBe(false);
      for (const d of outline(l, 32)) {
        const towards = (f: number) => normalise([0, 1, 2].map((k) => d[k] + f * (l.centre[k] - d[k])) as [number, number, number]);
        const inward = towards(0.02), outward = towards(-0.02);
        expect(contains(l, inward)).toBe(true);
        expect(contains(l, outward)).toBe(false);
      }
    }
  });

  it("a positive rotation turns it counter-clockwise on the map", () => {
    const tip = (rotation: number) => directionToMap(outline(light({ rotation, aspect: 0.1 }), 4)[0]);
    const flat = tip(0), turned = tip(0.3);
    expect(flat.t).toBeCloseTo(0.5, 9);
    expect(turned.t).toBeLessThan(0.5); // the right-hand tip rises (canvas y grows downwards)
    expect(turned.u).toBeGreaterThan(0.5);
  });
});

describe("where the cursor's surface point sends a light (envpaint/lights/placement.py)", () => {
  it("Reflection mirrors the view about the normal: equal angles, coplanar, the other side", () => {
    for (const n of directions(50, 11)) {
      const eye: V3 = [n[0] * 3 + 1, n[1] * 3 + 0.5, n[2] * 3 - 0.2];
      const v = normalise(eye), r = placedDirection("reflection", [0, 0, 0], n, eye);
      expect(r).toEqual(reflectedDirection(n, v));
      expect(dot(r, n)).toBeCloseTo(dot(v, n), 9);
      const plane = [n[1] * v[2] - n[2] * v[1], n[2] * v[0] - n[0] * v[2], n[0] * v[1] - n[1] * v[0]] as V3;
      expect(dot(r, plane)).toBeCloseTo(0, 9);
      expect(dot(r, v)).toBeCloseTo(2 * dot(n, v) ** 2 - 1, 9);
    }
  });

  it("Illumination faces the point (its normal); Rim lights it at the grazing angle from behind", () => {
    const n = normalise([1, 0.2, 0.1]), eye: V3 = [0, 0, 5];
    expect(placedDirection("illumination", [0, 0, 0], [2, 0.4, 0.2], eye)).toEqual(n);
    const c = placedDirection("rim", [0, 0, 0], n, eye);
    expect(dot(c, n)).toBeCloseTo(Math.sin(RIM_GRAZING), 9);
    expect(dot(c, [0, 0, 1])).toBeLessThan(0);
    // looking straight down the normal: the light sits above the point (t towards -Y)
    expect(rimDirection([0, 0, 1], [0, 0, 1])[1]).toBeGreaterThan(0.9);
  });

  it("rotate is Rz Ry Rx of the design's Euler angles and rotateBack its inverse", () => {
    const q = Math.PI / 2;
    expect(rotate([q, 0, 0], [0, 1, 0]).map((v) => Number(v.toFixed(12)) + 0)).toEqual([0, 0, 1]);
    expect(rotate([0, q, 0], [0, 0, 1]).map((v) => Number(v.toFixed(12)) + 0)).toEqual([1, 0, 0]);
    expect(rotate([0, 0, q], [1, 0, 0]).map((v) => Number(v.toFixed(12)) + 0)).toEqual([0, 1, 0]);
    // Rx first: turning +Y by Rx(90) gives +Z, which Ry(90) then takes to +X
    expect(rotate([q, q, 0], [0, 1, 0]).map((v) => Number(v.toFixed(12)) + 0)).toEqual([1, 0, 0]);
    const angles: V3 = [0.3, -1.1, 2.0];
    for (const d of directions(20, 5)) expect(angle(rotateBack(angles, rotate(angles, d)), d)).toBeLessThan(1e-7);
  });
});
