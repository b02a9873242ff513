import { describe, expect, it } from "vitest";
import { nearestVertex, onGround } from "../../src/tools/eyedropper";

describe("nearestVertex", () => {
  it("finds the closest position", () => {
    const positions = new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1]);
    expect(nearestVertex(positions, [0.9, 0.2, 0])).toBe(1);
    expect(nearestVertex(positions, [0.1, 0.1, 0.7])).toBe(3);
    expect(nearestVertex(positions, [0, 0, 0])).toBe(0);
  });
});

describe("onGround", () => {
  it("vertices of a ground object", () => {
    const meta = { objects: [{ vertexOffset: 0, vertexCount: 10, ground: false }, { vertexOffset: 10, vertexCount: 4, ground: true }] };
    expect([0, 9, 10, 13, 14].map((k) => onGround(meta, k))).toEqual([false, false, true, true, false]);
    expect(onGround(undefined, 0)).toBe(false);
  });
});
