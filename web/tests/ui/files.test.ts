import { describe, expect, it } from "vitest";
import { exportQuery } from "../../src/ui/files";

describe("files", () => {
  it("export query", () => {
    expect(exportQuery("exr", 2048, "blender")).toBe("/api/export?format=exr&width=2048&preset=blender");
  });
});

describe("kept versions", () => {
  it("labels a version with its number, time and stroke count", async () => {
    const { versionLabel } = await import("../../src/ui/files");
    const label = versionLabel({ number: 12, time: "2026-12-13T21:05:00Z", strokes: 1 });
    expect(label.startsWith("#12 · ")).toBe(true);
    expect(label.endsWith(" · 1 stroke")).toBe(true);
    expect(versionLabel({ number: 3, time: "not a time", strokes: 4 })).toBe("#3 · not a time · 4 strokes");
  });
});
