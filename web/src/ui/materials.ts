// Material objects of the project format (docs/project-format.md, envpaint/schema/project.schema.json)
// and an editor for one. Fields the user does not touch keep their exact values.

import type { App } from "../app";
import { hexToLinear, linearToHex, type RGB } from "../colour";
import type { Material } from "../protocol.gen";
import { h, row, select } from "./dom";

export type { Material };

export const MATERIAL_TYPES: [string, string][] = [
  ["lambert", "Lambert"], ["ggx", "GGX"], ["phong", "Phong"], ["blinn-phong", "Blinn-Phong"], ["ward", "Ward"],
  ["roughplastic", "Rough plastic"], ["principled", "Principled"], ["preset", "Preset"], ["merl", "Measured (MERL)"], ["gltf", "glTF materials"],
];

export const PRESETS = ["plastic", "rough-metal", "gold-paint", "aluminium-bronze"];

/** A valid material of `type` with the format's defaults (and sensible required values). */
export function defaultMaterial(type: string): Material {
  switch (type) {
    case "lambert": return { type, albedo: [0.8, 0.8, 0.8] };
    case "ggx": return { type, alpha: 0.2, kind: "dielectric", albedo: [0.8, 0.8, 0.8], ior: 1.5 };
    case "phong": return { type, albedo: [0.5, 0.5, 0.5], specular: [0.3, 0.3, 0.3], exponent: 40 };
    case "blinn-phong": return { type, albedo: [0.5, 0.5, 0.5], specular: [0.3, 0.3, 0.3], exponent: 120 };
    case "ward": return { type, albedo: [0.5, 0.5, 0.5], specular: [0.3, 0.3, 0.3], alpha: 0.15 };
    case "roughplastic": return { type, albedo: [0.5, 0.5, 0.5], alpha: 0.1, ior: 1.49 };
    case "principled": return { type, albedo: [0.5, 0.5, 0.5], metallic: 0, roughness: 0.5, specular: 0.5 };
    case "preset": return { type, name: "plastic" };
    case "merl": return { type, path: "" };
    case "gltf": return { type };
    default: throw new Error(`unknown material type "${type}"`);
  }
}

/** GGX switches its fields with `kind`. */
export function withGgxKind(m: Material, kind: string): Material {
  return kind === "metal"
    ? { type: "ggx", alpha: m.alpha ?? 0.2, kind, f0: [0.95, 0.64, 0.54] }
    : { type: "ggx", alpha: m.alpha ?? 0.2, kind, albedo: [0.8, 0.8, 0.8], ior: 1.5 };
}

interface NumberSpec { min?: number; max?: number; step: number; def: number }

const NUMBERS: Record<string, NumberSpec> = {
  alpha: { min: 0.001, max: 1, step: 0.01, def: 0.2 },
  ior: { min: 1.0001, max: 4, step: 0.01, def: 1.5 },
  exponent: { min: 0.1, max: 100000, step: 1, def: 40 },
  metallic: { min: 0, max: 1, step: 0.05, def: 0 },
  roughness: { min: 0, max: 1, step: 0.05, def: 0.5 },
};

/** Principled's specular is one number (Mitsuba's), the analytic models' an RGB weight. */
const SCALAR_SPECULAR: NumberSpec = { min: 0, max: 1, step: 0.05, def: 0.5 };

function isColour(m: Material, field: string): boolean {
  return COLOURS.includes(field) && !(m.type === "principled" && field === "specular");
}

const COLOURS = ["albedo", "specular", "f0"];

/** Which fields the editor shows for a material. */
export function fieldsOf(m: Material): string[] {
  switch (m.type) {
    case "lambert": return ["albedo"];
    case "ggx": return m.kind === "metal" ? ["kind", "alpha", "f0"] : ["kind", "alpha", "albedo", "ior"];
    case "phong": case "blinn-phong": return ["albedo", "specular", "exponent"];
    case "ward": return ["albedo", "specular", "alpha"];
    case "roughplastic": return ["albedo", "alpha", "ior"];
    case "principled": return ["albedo", "metallic", "roughness", "specular"];
    case "preset": return ["name"];
    case "merl": return ["path"];
    default: return [];
  }
}

/**
 * An editor for `material` on an object whose mesh is `mesh`. `onChange` gets a new material
 * object on every edit; `uploadBrdf` stores a MERL file and resolves to its path.
 */
export function materialEditor(app: App, index: number, material: Material, mesh: string,
  onChange: (m: Material) => void, uploadBrdf: (f: File) => Promise<string>): HTMLElement {
  const isGltfMesh = /\.(glb|gltf)$/i.test(mesh);
  const types = MATERIAL_TYPES.filter(([t]) => t !== "gltf" || isGltfMesh || material.type === "gltf");
  const typeSelect = select(`material-type`, types, material.type, (t) => onChange(defaultMaterial(t)),
    `Material of object ${index + 1}`);
  const rows: HTMLElement[] = [row("Material", typeSelect)];
  for (const field of fieldsOf(material)) {
    const testid = `material-${field}`;
    if (field === "kind") {
      rows.push(row("Kind", select(testid, [["dielectric", "Dielectric"], ["metal", "Metal"]], String(material.kind ?? "dielectric"),
        (k) => onChange(withGgxKind(material, k)), `Kind of object ${index + 1}`)));
    } else if (field === "name") {
      rows.push(row("Preset", select(testid, PRESETS.map((p) => [p, p]), String(material.name), (n) => onChange({ ...material, name: n }), `Preset of object ${index + 1}`)));
    } else if (field === "path") {
      const input = h("input", { type: "file", accept: ".binary", class: "hidden-file", "data-testid": "material-merl-file", "aria-label": `MERL BRDF file of object ${index + 1}` });
      const label = h("span", { class: "mono small path", "data-testid": testid }, String(material.path || "no file yet"));
      const pick = h("button", { type: "button", class: "btn small", "data-testid": "material-merl-upload", onclick: () => input.click() }, "Upload .binary…");
      input.addEventListener("change", async () => {
        const f = input.files?.[0];
        input.value = "";
        if (!f) return;
        try {
          onChange({ ...material, path: await uploadBrdf(f) });
        } catch (err) {
          app.messages.error(prefixed(f.name, (err as Error).message));
        }
      });
      rows.push(row("BRDF", h("div", { class: "inline" }, pick, label, input)));
    } else if (isColour(material, field)) {
      const value = (material[field] as RGB | undefined) ?? [0.5, 0.5, 0.5];
      const input = h("input", { type: "color", class: "colour-input", "data-testid": testid, "aria-label": `${label(field, material.type)} of object ${index + 1}`, value: linearToHex(value) });
      input.addEventListener("change", () => onChange({ ...material, [field]: roundRgb(hexToLinear(input.value)) }));
      rows.push(row(label(field, material.type), input, h("span", { class: "muted mono small" }, value.map((c) => c.toFixed(2)).join(" "))));
    } else {
      const spec = field === "specular" ? SCALAR_SPECULAR : NUMBERS[field];
      const input = h("input", { type: "number", class: "num", step: spec.step, min: spec.min, max: spec.max, "data-testid": testid, "aria-label": `${label(field)} of object ${index + 1}`, value: String(material[field] ?? spec.def) });
      input.addEventListener("change", () => {
        const v = Number(input.value);
        if (!Number.isFinite(v)) return app.messages.error(`${label(field)}: not a number`);
        onChange({ ...material, [field]: v });
      });
      rows.push(row(label(field), input));
    }
  }
  return h("div", { class: "stack tight" }, ...rows);
}

function label(field: string, type = ""): string {
  if (type === "principled" && field === "albedo") return "Base colour";
  return ({ albedo: "Albedo", specular: "Specular", f0: "F0", alpha: "Roughness α", ior: "IOR", exponent: "Exponent",
    metallic: "Metallic", roughness: "Roughness" } as Record<string, string>)[field] ?? field;
}

function roundRgb(c: RGB): RGB {
  return c.map((v) => Math.round(v * 1e4) / 1e4) as RGB;
}

/** Prefixes a message with a file name unless it already names it. */
export function prefixed(fileName: string, message: string): string {
  return message.includes(fileName) ? message : `${fileName}: ${message}`;
}
