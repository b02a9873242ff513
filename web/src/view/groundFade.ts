// The ground fades into the backdrop instead of ending in a hard edge (the view only; exported
// renders and the composite keep the whole ground). Opaque out to `start` from the objects'
// centre, transparent at `end`, the nearest edge of the ground; smoothstep in between.

export interface Box2 {
  /** Bounds in world x and z: [minX, minZ, maxX, maxZ]. */
  xz: [number, number, number, number];
}

export interface Fade {
  centre: [number, number];
  start: number;
  end: number;
}

/** The fade of a ground with bounds `ground` around objects with bounds `objects`. */
export function groundFade(ground: Box2, objects: Box2[]): Fade {
  const [gx0, gz0, gx1, gz1] = ground.xz;
  const boxes = objects.length ? objects : [ground];
  const x0 = Math.min(...boxes.map((b) => b.xz[0])), z0 = Math.min(...boxes.map((b) => b.xz[1]));
  const x1 = Math.max(...boxes.map((b) => b.xz[2])), z1 = Math.max(...boxes.map((b) => b.xz[3]));
  const centre: [number, number] = [(x0 + x1) / 2, (z0 + z1) / 2];
  const reach = Math.hypot(x1 - x0, z1 - z0) / 2; // the objects' footprint radius
  const end = Math.max(0, Math.min(centre[0] - gx0, gx1 - centre[0], centre[1] - gz0, gz1 - centre[1]));
  const start = Math.min(Math.max(2 * reach, 0.5 * end), 0.85 * end);
  return { centre, start, end };
}
