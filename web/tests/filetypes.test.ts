import { describe, expect, it } from "vitest";
import table from "../../envpaint/data/filetypes.json";
import { acceptOf, BRDF, endingOf, ENVIRONMENT, isOfType, MESH, PLATE } from "../src/filetypes";

describe("file types (envpaint/data/filetypes.json)", () => {
  it("are the engine's table", () => {
    expect(MESH.endings).toEqual(table.mesh.endings);
    expect(PLATE.endings).toEqual(table.plate.endings);
    expect(BRDF.endings).toEqual([".binary"]);
    expect(ENVIRONMENT.endings).toEqual([".exr", ".hdr"]); // the base HDRIs the engine keeps
    expect(MESH.endings).toContain(".gltf"); // the page once took a .gltf the upload refused
  });

  it("match a name's ending in any case, and only its last one", () => {
    expect(endingOf("Bunny.OBJ")).toBe(".obj");
    expect(endingOf("archive.obj.zip")).toBe(".zip");
    expect(endingOf("noending")).toBe("");
    expect(isOfType("scene.GLTF", MESH)).toBe(true);
    expect(isOfType("photo.obj.png", MESH)).toBe(false);
    expect(isOfType("photo.obj.png", PLATE)).toBe(true);
    expect(acceptOf(PLATE)).toBe(table.plate.endings.join(","));
  });
});
