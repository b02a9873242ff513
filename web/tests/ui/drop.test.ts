import { describe, expect, it } from "vitest";
import { kindOf } from "../../src/ui/drop";

describe("dropped files", () => {
  it("a dropped file's kind: plate, mesh, or none", () => {
    for (const name of ["a.PNG", "b.jpg", "c.jpeg", "d.exr", "e.HDR"]) expect(kindOf(name)).toBe("plate");
    expect(kindOf("bunny.obj")).toBe("mesh");
    expect(kindOf("x.tif")).toBeNull();
    // every mesh ending the engine reads, in any case (a dropped .gltf or .off is a mesh)
    for (const ending of ["obj", "ply", "stl", "glb", "gltf", "off"]) expect(kindOf(`m.${ending.toUpperCase()}`)).toBe("mesh");
    expect(kindOf("gold.binary")).toBe("brdf");
  });
});
