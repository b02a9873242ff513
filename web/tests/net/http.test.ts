import { describe, expect, it } from "vitest";
import { fileNameFrom } from "../../src/net/http";

describe("downloads", () => {
  it("download names", () => {
    expect(fileNameFrom('attachment; filename="env.exr"')).toBe("env.exr");
    expect(fileNameFrom("attachment; filename*=UTF-8''my%20env.hdr")).toBe("my env.hdr");
    expect(fileNameFrom(null)).toBeNull();
  });
});
