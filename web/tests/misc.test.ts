import { describe, expect, it } from "vitest";
import { backoffMs, socketUrl, tokenFromSearch } from "../src/net/connection";
import { fileNameFrom } from "../src/net/http";
import { exportQuery } from "../src/ui/files";
import { uniqueName } from "../src/ui/scene";
import { defaultMaterial, fieldsOf, MATERIAL_TYPES, withGgxKind } from "../src/ui/materials";
import { toneMap } from "../src/ui/environment";
import { toDisplay8 } from "../src/colour";
import projectSchemaText from "../../envpaint/schema/project.schema.json?raw";

describe("connection helpers", () => {
  it("reads the token and builds the socket URL", () => {
    expect(tokenFromSearch("?token=abc_12-3&x=1")).toBe("abc_12-3");
    expect(tokenFromSearch("")).toBe("");
    expect(socketUrl({ protocol: "http:", host: "127.0.0.1:8765" }, "t k")).toBe("ws://127.0.0.1:8765/ws?token=t%20k");
  });

  it("backs off from 250 ms, doubling, up to 5 s", () => {
    expect([0, 1, 2, 3, 4, 5, 10].map(backoffMs)).toEqual([250, 500, 1000, 2000, 4000, 5000, 5000]);
  });
});

describe("files", () => {
  it("export query and download names", () => {
    expect(exportQuery("exr", 2048, "blender")).toBe("/api/export?format=exr&width=2048&preset=blender");
    expect(fileNameFrom('attachment; filename="env.exr"')).toBe("env.exr");
    expect(fileNameFrom("attachment; filename*=UTF-8''my%20env.hdr")).toBe("my env.hdr");
    expect(fileNameFrom(null)).toBeNull();
  });

  it("object names are unique and tame", () => {
    expect(uniqueName("teapot.obj", [])).toBe("teapot");
    expect(uniqueName("teapot.obj", ["teapot", "teapot-2"])).toBe("teapot-3");
    expect(uniqueName("wéird name!.ply", [])).toBe("w_ird name_");
  });
});

describe("materials", () => {
  it("every offered type has defaults whose fields are the editor's", () => {
    for (const [type] of MATERIAL_TYPES) {
      const m = defaultMaterial(type);
      expect(m.type).toBe(type);
      for (const f of fieldsOf(m)) if (f !== "kind") expect(f in m).toBe(true);
    }
    expect(() => defaultMaterial("chrome")).toThrow(/unknown material/);
  });

  it("every offered type's defaults are fields the project schema allows, in its ranges", () => {
    const schema = JSON.parse(projectSchemaText);
    const defs = schema.$defs as Record<string, { properties: Record<string, { minimum?: number; maximum?: number; exclusiveMinimum?: number }> }>;
    const rule = (type: string) => (schema.$defs.material.allOf as { if: { properties: { type: { const: string } } }; then: { $ref: string } }[])
      .find((r) => r.if.properties.type.const === type)!.then.$ref.split("/").pop()!;
    for (const [type] of MATERIAL_TYPES) {
      const m = defaultMaterial(type);
      const props = type === "ggx" ? { ...defs.materialGgxDielectric?.properties, ...defs[rule(type)].properties } : defs[rule(type)].properties;
      for (const [key, value] of Object.entries(m)) {
        expect(Object.keys(props), `${type}.${key}`).toContain(key);
        const p = props[key];
        if (typeof value === "number") {
          if (p.minimum !== undefined) expect(value).toBeGreaterThanOrEqual(p.minimum);
          if (p.maximum !== undefined) expect(value).toBeLessThanOrEqual(p.maximum);
          if (p.exclusiveMinimum !== undefined) expect(value).toBeGreaterThan(p.exclusiveMinimum);
        }
      }
    }
    expect(fieldsOf(defaultMaterial("principled"))).toEqual(["albedo", "metallic", "roughness", "specular"]);
  });

  it("phong-like defaults conserve energy (albedo + specular <= 1)", () => {
    for (const t of ["phong", "blinn-phong", "ward"]) {
      const m = defaultMaterial(t) as unknown as { albedo: number[]; specular: number[] };
      m.albedo.forEach((a, k) => expect(a + m.specular[k]).toBeLessThanOrEqual(1));
    }
  });

  it("GGX kinds carry only their own fields", () => {
    const metal = withGgxKind(defaultMaterial("ggx"), "metal");
    expect(Object.keys(metal).sort()).toEqual(["alpha", "f0", "kind", "type"]);
    const diel = withGgxKind(metal, "dielectric");
    expect(Object.keys(diel).sort()).toEqual(["albedo", "alpha", "ior", "kind", "type"]);
  });
});

describe("environment preview", () => {
  it("tone-maps each pixel with exposure and sRGB, row 0 first", () => {
    const env = new Float32Array([0.5, 0.25, 0, 2, 1, 0.125]); // 1 x 2 x 3
    const out = new Uint8ClampedArray(8);
    toneMap(env, 2, 1, -1, out);
    expect(Array.from(out)).toEqual([toDisplay8(0.5, -1), toDisplay8(0.25, -1), 0, 255, 255, toDisplay8(1, -1), toDisplay8(0.125, -1), 255]);
  });
});

describe("kept versions", () => {
  it("labels a version with its number, time and stroke count", async () => {
    const { versionLabel } = await import("../src/ui/files");
    const label = versionLabel({ number: 12, time: "2026-12-13T21:05:00Z", strokes: 1 });
    expect(label.startsWith("#12 · ")).toBe(true);
    expect(label.endsWith(" · 1 stroke")).toBe(true);
    expect(versionLabel({ number: 3, time: "not a time", strokes: 4 })).toBe("#3 · not a time · 4 strokes");
  });
});
