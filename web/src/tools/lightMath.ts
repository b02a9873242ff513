// The map canvas' geometry: world directions <-> the lat-long canvas in the Mitsuba layout
// (docs/conventions.md, envpaint/io/envmap.py: u = atan2(x, -z) / 2π from the left, t =
// acos(y) / π from the top), a placed light's outline (envpaint/lights/shapes.py: drawn in
// the gnomonic plane at its centre, e1 along the horizon, e2 up, rotated counter-clockwise)
// and the directions a surface point sends the cursor marker to (envpaint/lights/placement.py).

export type V3 = readonly [number, number, number];

/** What the outline and the hit test read of a light (the state's lights carry it). */
export interface LightGeometry {
  shape: "rectangle" | "strip" | "disc";
  centre: V3;
  /** Full angular width along e1, radians. */
  size: number;
  /** Height / width in the gnomonic plane. */
  aspect: number;
  /** Roll about the centre, radians, counter-clockwise on the map. */
  rotation: number;
}

export type Method = "reflection" | "illumination" | "rim";

const TAU = 2 * Math.PI;
/** placement.DEFAULT_GRAZING: a rim light's elevation above the tangent plane. */
export const RIM_GRAZING = (15 * Math.PI) / 180;

const dot = (a: V3, b: V3) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a: V3, b: V3): [number, number, number] =>
  [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

export function normalise(v: V3): [number, number, number] {
  const n = Math.hypot(v[0], v[1], v[2]);
  if (!(n > 1e-12)) throw new Error("not a direction: zero length");
  return [v[0] / n, v[1] / n, v[2] / n];
}

/** (u, t) of a direction: u in [0, 1) from the left, t in [0, 1] from the top. */
export function directionToMap(d: V3): { u: number; t: number } {
  const [x, y, z] = normalise(d);
  let u = Math.atan2(x, -z) / TAU;
  u -= Math.floor(u);
  if (u >= 1) u = 0;
  return { u, t: Math.acos(Math.max(-1, Math.min(1, y))) / Math.PI };
}

/** The direction at (u, t); u wraps, t is clamped to [0, 1]. */
export function mapToDirection(u: number, t: number): [number, number, number] {
  const phi = TAU * u, theta = Math.PI * Math.max(0, Math.min(1, t));
  return [Math.sin(phi) * Math.sin(theta), Math.cos(theta), -Math.cos(phi) * Math.sin(theta)];
}

/** Canvas position (CSS px) of (u, t) on a width x height canvas: x = u w, y = t h. */
export function mapToCanvas(u: number, t: number, width: number, height: number): [number, number] {
  return [u * width, t * height];
}

export function canvasToMap(x: number, y: number, width: number, height: number): { u: number; t: number } {
  const u = x / width;
  return { u: u - Math.floor(u), t: Math.max(0, Math.min(1, y / height)) };
}

/** Where an env image of `rows` rows is drawn (top, height) on a canvas `height` high so that
 * row j's centre lands at t = j / (rows - 1), the Mitsuba layout's rows. */
export function imageRows(rows: number, height: number): { top: number; height: number } {
  const step = height / Math.max(1, rows - 1);
  return { top: -step / 2, height: height + step };
}

/** A light's frame (e1 width axis, e2 height axis), as Light.frame. */
export function lightFrame(centre: V3, rotation: number): { e1: [number, number, number]; e2: [number, number, number] } {
  const c = normalise(centre);
  let e1 = cross(c, [0, 1, 0]);
  const n = Math.hypot(...e1);
  e1 = n > 1e-12 ? [e1[0] / n, e1[1] / n, e1[2] / n] : [-Math.sign(c[1]) || -1, 0, 0];
  const e2 = cross(e1, c);
  const cs = Math.cos(rotation), sn = Math.sin(rotation);
  return {
    e1: [cs * e1[0] + sn * e2[0], cs * e1[1] + sn * e2[1], cs * e1[2] + sn * e2[2]],
    e2: [-sn * e1[0] + cs * e2[0], -sn * e1[1] + cs * e2[1], -sn * e1[2] + cs * e2[2]],
  };
}

/** Half-extents (a, b) in the gnomonic plane: tan(size / 2) and aspect times it. */
export function halfExtents(light: Pick<LightGeometry, "size" | "aspect">): [number, number] {
  const a = Math.tan(light.size / 2);
  return [a, light.aspect * a];
}

/** The boundary as `n` directions, counter-clockwise (edges are great circles). */
export function outline(light: LightGeometry, n = 64): [number, number, number][] {
  const c = normalise(light.centre);
  const { e1, e2 } = lightFrame(c, light.rotation);
  const [a, b] = halfExtents(light);
  const out: [number, number, number][] = [];
  for (let k = 0; k < n; k++) {
    let x: number, y: number;
    if (light.shape === "disc") {
      const phi = (TAU * k) / n;
      x = a * Math.cos(phi); y = b * Math.sin(phi);
    } else {
      // the rectangle's perimeter at a constant parameter per side, from the middle of the +e1 edge
      const s = ((4 * k) / n + 0.5) % 4, side = Math.floor(s), f = 2 * (s - side) - 1;
      [x, y] = [[a, b * f], [-a * f, b], [-a, -b * f], [a * f, -b]][side] as [number, number];
    }
    out.push(normalise([c[0] + x * e1[0] + y * e2[0], c[1] + x * e1[1] + y * e2[1], c[2] + x * e1[2] + y * e2[2]]));
  }
  return out;
}

/** Whether direction d falls inside the light's hard-edged shape. */
export function contains(light: LightGeometry, d: V3): boolean {
  const c = normalise(light.centre), v = normalise(d);
  const along = dot(v, c);
  if (along <= 1e-9) return false;
  const { e1, e2 } = lightFrame(c, light.rotation);
  const [a, b] = halfExtents(light);
  const x = dot(v, e1) / along, y = dot(v, e2) / along;
  return light.shape === "disc" ? (x / a) ** 2 + (y / b) ** 2 <= 1 : Math.abs(x) <= a && Math.abs(y) <= b;
}

/** Canvas polylines of a closed loop of directions, cut where it crosses the u seam (a jump
 * of more than half the width), so no line runs across the whole map. */
export function polylines(dirs: readonly V3[], width: number, height: number): [number, number][][] {
  const pts = dirs.map((d) => { const { u, t } = directionToMap(d); return mapToCanvas(u, t, width, height); });
  if (pts.length < 2) return [];
  const pieces: [number, number][][] = [[pts[0]]];
  for (let k = 1; k <= pts.length; k++) {
    const p = pts[k % pts.length], prev = pts[k - 1];
    if (Math.abs(p[0] - prev[0]) > width / 2) pieces.push([]);
    pieces[pieces.length - 1].push(p);
  }
  const last = pieces[pieces.length - 1];
  // the closing edge did not cross the seam: the last piece runs on into the first
  if (pieces.length > 1 && last[last.length - 1] === pts[0]) pieces[0] = [...pieces.pop()!, ...pieces[0].slice(1)];
  return pieces.filter((l) => l.length > 1);
}

/** Unit direction from `point` towards `eye`. */
export function viewDirection(point: V3, eye: V3): [number, number, number] {
  return normalise([eye[0] - point[0], eye[1] - point[1], eye[2] - point[2]]);
}

/** The mirror of the view about the normal: where the surface point reflects (2 (n.v) n - v). */
export function reflectedDirection(normal: V3, view: V3): [number, number, number] {
  const n = normalise(normal), v = normalise(view), k = 2 * dot(n, v);
  return normalise([k * n[0] - v[0], k * n[1] - v[1], k * n[2] - v[2]]);
}

/** Rim: sin(g) n - cos(g) t, t the tangent towards the eye (placement.rim_direction). */
export function rimDirection(normal: V3, view: V3, grazing = RIM_GRAZING): [number, number, number] {
  const n = normalise(normal), v = normalise(view);
  let t: V3 = [v[0] - dot(v, n) * n[0], v[1] - dot(v, n) * n[1], v[2] - dot(v, n) * n[2]];
  if (Math.hypot(...t) < 1e-9) {
    t = [n[1] * n[0], -1 + n[1] * n[1], n[1] * n[2]]; // towards -Y
    if (Math.hypot(...t) < 1e-9) t = [-n[2] * n[0], -n[2] * n[1], 1 - n[2] * n[2]];
  }
  const u = normalise(t), s = Math.sin(grazing), co = Math.cos(grazing);
  return normalise([s * n[0] - co * u[0], s * n[1] - co * u[1], s * n[2] - co * u[2]]);
}

/** Where a method sends a light from a surface point: the cursor marker on the canvas. */
export function placedDirection(method: Method, point: V3, normal: V3, eye: V3): [number, number, number] {
  if (method === "illumination") return normalise(normal);
  const v = viewDirection(point, eye);
  return method === "reflection" ? reflectedDirection(normal, v) : rimDirection(normal, v);
}

/** R = Rz(γ) Ry(β) Rx(α) of the design's Euler angles (envpaint/maths/rotation.py), applied to v. */
export function rotate(angles: V3, v: V3): [number, number, number] {
  const [ca, sa] = [Math.cos(angles[0]), Math.sin(angles[0])];
  const [cb, sb] = [Math.cos(angles[1]), Math.sin(angles[1])];
  const [cg, sg] = [Math.cos(angles[2]), Math.sin(angles[2])];
  const x1 = v[0], y1 = ca * v[1] - sa * v[2], z1 = sa * v[1] + ca * v[2];
  const x2 = cb * x1 + sb * z1, y2 = y1, z2 = -sb * x1 + cb * z1;
  return [cg * x2 - sg * y2, sg * x2 + cg * y2, z2];
}

/** R^T v, the inverse of rotate(angles, v). */
export function rotateBack(angles: V3, v: V3): [number, number, number] {
  const [ca, sa] = [Math.cos(angles[0]), Math.sin(angles[0])];
  const [cb, sb] = [Math.cos(angles[1]), Math.sin(angles[1])];
  const [cg, sg] = [Math.cos(angles[2]), Math.sin(angles[2])];
  const x2 = cg * v[0] + sg * v[1], y2 = -sg * v[0] + cg * v[1], z2 = v[2];
  const x1 = cb * x2 - sb * z2, y1 = y2, z1 = sb * x2 + cb * z2;
  return [x1, ca * y1 + sa * z1, -sa * y1 + ca * z1];
}
