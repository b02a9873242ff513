import { describe, expect, it } from "vitest";
import type { LightState } from "../../src/protocol.gen";
import { fieldText, fieldUpdate, matchToggle } from "../../src/ui/lights";

const light: LightState = {
  id: "l1", name: "Light 1", hidden: false, match: false, shape: "rectangle", centre: [0, 0, 1], size: Math.PI / 6, aspect: 0.5,
  rotation: -Math.PI / 4, softness: Math.PI / 90, colour: [1, 0.9, 0.8], intensity: 4,
};

describe("a light's row", () => {
  it("shows angles in degrees and sends them in radians", () => {
    expect(fieldText(light, "size")).toBe("30");
    expect(fieldText(light, "rotation")).toBe("-45");
    expect(fieldText(light, "softness")).toBe("2");
    expect(fieldText(light, "aspect")).toBe("0.5");
    expect(fieldUpdate(light, "size", "45")).toEqual({ type: "light.update", id: "l1", size: expect.closeTo(Math.PI / 4, 12) });
    expect(fieldUpdate(light, "rotation", "90")).toEqual({ type: "light.update", id: "l1", rotation: expect.closeTo(Math.PI / 2, 12) });
    expect(fieldUpdate(light, "intensity", "12.5")).toEqual({ type: "light.update", id: "l1", intensity: 12.5 });
    expect(fieldUpdate(light, "aspect", "0.15")).toEqual({ type: "light.update", id: "l1", aspect: 0.15 });
  });

  it("sends nothing for a value that cannot be one", () => {
    for (const [field, text] of [["size", "0"], ["size", ""], ["aspect", "-1"], ["softness", "-2"], ["intensity", "-1"], ["rotation", "abc"]] as const) {
      expect(fieldUpdate(light, field, text)).toBeNull();
    }
  });

  it("toggles match this colour", () => {
    expect(matchToggle(light)).toEqual({ type: "light.update", id: "l1", match: true });
    expect(matchToggle({ ...light, match: true })).toEqual({ type: "light.update", id: "l1", match: false });
  });
});
