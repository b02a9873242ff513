import { describe, expect, it } from "vitest";
import { ENV_PRESETS, priorImageLabel, toneMap } from "../../src/ui/environment";
import { toDisplay8 } from "../../src/colour";
import schema from "../../../envpaint/server/protocol.schema.json";

describe("environment preview", () => {
  it("tone-maps each pixel with exposure and sRGB, row 0 first", () => {
    const env = new Float32Array([0.5, 0.25, 0, 2, 1, 0.125]); // 1 x 2 x 3
    const out = new Uint8ClampedArray(8);
    toneMap(env, 2, 1, -1, out);
    expect(Array.from(out)).toEqual([toDisplay8(0.5, -1), toDisplay8(0.25, -1), 0, 255, 255, toDisplay8(1, -1), toDisplay8(0.125, -1), 255]);
  });
});

describe("prior row", () => {
  it("names the HDRI the design starts from, and nothing for a colour", () => {
    expect(priorImageLabel({ priorImage: { path: "environments/Sunset_HDRI.exr", preset: "mitsuba" } })).toBe("Sunset_HDRI.exr");
    expect(priorImageLabel({ priorImage: null })).toBeNull();
    expect(priorImageLabel({})).toBeNull();
  });

  it("offers every lat-long layout prior.image takes (the protocol's schema)", () => {
    const layouts = schema.$defs.PriorImage.properties.preset.enum;
    expect(ENV_PRESETS.map(([p]) => p).sort()).toEqual([...layouts].sort());
  });
});
