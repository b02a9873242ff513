import { describe, expect, it } from "vitest";
import type { StrokeState } from "../../src/protocol.gen";
import { reachedLabel, reasons, withNames } from "../../src/ui/strokeReport";

const stroke = (attainment: Partial<StrokeState["attainment"]>): StrokeState => ({
  id: "s2", brush: "diffuse", color: [0.5, 0.2, 0.1], points: [[0, 0, 0]], radius: 0.1, eye: [0, 0, 3],
  rotation: [0, 0, 0], hidden: false, name: "Stroke 2", strength: 1, locked: false, orphaned: false,
  attainment: { status: "met", achieved: [0.5, 0.2, 0.1], miss: 0.02, conflicts: [], limits: [], advice: [], ...attainment },
});

describe("a stroke's attainment in its row", () => {
  it("shows the percentage reached, or why there is none", () => {
    expect(reachedLabel(stroke({ miss: 0.123 }))).toBe("88 %");
    expect(reachedLabel(stroke({ miss: 2.5 }))).toBe("0 %");
    expect(reachedLabel(stroke({ status: "orphaned", achieved: null, miss: null }))).toBe("off the mesh");
  });

  it("names the strokes that pull a missed one off, by their names", () => {
    const names = new Map([["s1", "warm key"], ["s12", "rim"], ["s2", "Stroke 2"]]);
    const s = stroke({
      status: "missed", miss: 0.3, conflicts: [{ stroke: "s1", push: 0.2 }, { stroke: null, push: 0.05 }],
      advice: ["raise its strength (now 1) or lock it to have s1, s12 give way"],
    });
    expect(reasons(s, names)).toEqual([
      "Pulled off by warm key, the prior.",
      "Try: raise its strength (now 1) or lock it to have warm key, rim give way.",
    ]);
    expect(withNames("s12 and s1", names)).toBe("rim and warm key");
    expect(reasons(stroke({}), names)).toEqual([]);
  });
});
