import { describe, expect, it } from "vitest";
import { lightAddMessage, lightPlaceMessage, presetMessage } from "../../src/tools/light";
import { METHODS, PRESETS, SHAPES } from "../../src/ui/lights";
import schema from "../../../envpaint/server/protocol.schema.json";

type Def = { required: string[]; properties: Record<string, unknown> };
const defs = schema.$defs as unknown as Record<string, Def>;

/** Every key is one the schema allows, and every required one (but seq, the connection's) is there. */
function fits(msg: object, def: Def): void {
  for (const key of Object.keys(msg)) expect(Object.keys(def.properties)).toContain(key);
  for (const key of def.required.filter((k) => k !== "seq")) expect(msg).toHaveProperty(key);
}

const pick = { point: [0.1, 0.4, 0.2] as [number, number, number], normal: [0, 0.6, 0.8] as [number, number, number] };
const eye: [number, number, number] = [0, 1, 3];

describe("the light tool's messages", () => {
  it("a click sends light.add with the tool's method and shape, the picked point, its normal and the eye", () => {
    const msg = lightAddMessage({ method: "illumination", shape: "strip" }, pick, eye);
    expect(msg).toEqual({ type: "light.add", method: "illumination", shape: "strip", point: pick.point, normal: pick.normal, eye });
    fits(msg, defs.LightAdd);
  });

  it("Shift+click re-places the selected light by the tool's method (light.update place)", () => {
    const msg = lightPlaceMessage("l3", { method: "rim", shape: "disc" }, pick, eye);
    expect(msg).toEqual({ type: "light.update", id: "l3", place: { method: "rim", point: pick.point, normal: pick.normal, eye } });
    fits(msg, defs.LightUpdate);
    fits(msg.place!, defs.LightPlacement);
  });

  it("a preset is sent with the view's eye and target", () => {
    const msg = presetMessage("soft-overhead", eye, [0, 0.4, 0]);
    expect(msg).toEqual({ type: "light.preset", name: "soft-overhead", eye, target: [0, 0.4, 0] });
    fits({ ...msg, replace: true }, defs.LightPresetApply);
  });

  it("offers exactly the protocol's methods, shapes and presets", () => {
    const en = (name: string) => [...(defs[name] as unknown as { enum: string[] }).enum].sort();
    expect(METHODS.map(([m]) => m).sort()).toEqual(en("LightMethod"));
    expect(SHAPES.map(([s]) => s).sort()).toEqual(en("LightShape"));
    expect(PRESETS.map(([p]) => p).sort()).toEqual(en("LightPreset"));
  });
});
