import { describe, expect, it } from "vitest";
import { defaultMaterial, fieldsOf, MATERIAL_TYPES, withGgxKind } from "../../src/ui/materials";
import projectSchemaText from "../../../envpaint/schema/project.schema.json?raw";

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
