import { describe, expect, it } from "vitest";
import { fitPlate, platePixel } from "../../src/view/plate";

describe("plate mode geometry", () => {
  it("fits the plate's aspect, centred, bars on the long side", () => {
    const wide = fitPlate(1000, 600, 1920, 1080); // the plate is wider than the view: bars above and below
    expect(wide.width).toBe(1000);
    expect(Math.abs(wide.width / wide.height - 1920 / 1080)).toBeLessThan(1 / wide.height);
    expect(wide.top).toBe(Math.floor((600 - wide.height) / 2));
    expect(wide.left).toBe(0);
    const tall = fitPlate(1000, 600, 600, 800); // portrait plate: bars left and right
    expect(tall).toEqual({ left: 275, top: 0, width: 450, height: 600 });
    expect(fitPlate(300, 200, 3, 2)).toEqual({ left: 0, top: 0, width: 300, height: 200 });
  });

  it("maps client positions to plate pixels, centres at integers", () => {
    const canvas = { left: 10, top: 20, width: 200, height: 100 };
    // the plate is 4000 x 2000: canvas pixel column c covers plate columns 20c .. 20c + 20
    expect(platePixel(10, 20, canvas, 4000, 2000)).toEqual({ x: -0.5, y: -0.5 });
    expect(platePixel(210, 120, canvas, 4000, 2000)).toEqual({ x: 3999.5, y: 1999.5 });
    expect(platePixel(110, 70, canvas, 4000, 2000)).toEqual({ x: 1999.5, y: 999.5 });
    const p = platePixel(10 + 200 * (7.5 / 4000), 20 + 100 * (3.5 / 2000), canvas, 4000, 2000)!;
    expect(p.x).toBeCloseTo(7, 9);
    expect(p.y).toBeCloseTo(3, 9);
    expect(platePixel(9, 50, canvas, 4000, 2000)).toBeNull();
    expect(platePixel(50, 121, canvas, 4000, 2000)).toBeNull();
  });
});
