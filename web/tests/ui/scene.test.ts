import { describe, expect, it } from "vitest";
import { uniqueName } from "../../src/ui/scene";

describe("scene objects", () => {
  it("object names are unique and tame", () => {
    expect(uniqueName("teapot.obj", [])).toBe("teapot");
    expect(uniqueName("teapot.obj", ["teapot", "teapot-2"])).toBe("teapot-3");
    expect(uniqueName("wéird name!.ply", [])).toBe("w_ird name_");
  });
});
