import { describe, expect, it } from "vitest";
import type { App } from "../../src/app";
import type { CompositeState } from "../../src/protocol.gen";
import { changedSettings, compositeQuery, isPlateFile, pixelAtFraction, plateKey, PlatePicks } from "../../src/ui/photo";

describe("photo panel helpers", () => {
  it("maps a click by fraction to the plate pixel under it (pixel i centred at i)", () => {
    // the centre of pixel (17, 5) of a 480 x 320 plate, wherever the thumbnail is drawn
    expect(pixelAtFraction(17.5 / 480, 5.5 / 320, 480, 320)).toEqual({ x: 17, y: 5 });
    expect(pixelAtFraction(0, 0, 480, 320)).toEqual({ x: 0, y: 0 });
    expect(pixelAtFraction(1, 1, 480, 320)).toEqual({ x: 479, y: 319 });
    expect(pixelAtFraction(-0.2, 1.4, 480, 320)).toEqual({ x: 0, y: 319 });
    // a click a hair off a centre still picks that pixel
    expect(pixelAtFraction(100.5 / 480 + 1e-9, 200.5 / 320 - 1e-9, 480, 320)).toEqual({ x: 100, y: 200 });
  });

  it("a tilt replaces a horizon and the other way round; other fields stay", () => {
    const base = { plate: "plates/a.png", fov_y: 40, horizon: 0.4, shadow_catcher: false };
    expect(changedSettings(base, { tilt: 10 })).toEqual({ plate: "plates/a.png", fov_y: 40, tilt: 10, shadow_catcher: false });
    expect(changedSettings({ plate: "p.png", tilt: 3 }, { horizon: 0.5 })).toEqual({ plate: "p.png", horizon: 0.5 });
    expect(changedSettings(base, { fov_y: 55 })).toEqual({ ...base, fov_y: 55 });
    expect(base.horizon).toBe(0.4); // not mutated
  });


  it("the plate key changes with the path and the true size only", () => {
    const c = (plate: string, width: number): CompositeState => ({
      settings: { plate, fov_y: 30 }, width, height: 320, camera: { eye: [0, 1, 3], target: [0, 0, 0], fov_y: 30 }, shadowCatcher: true });
    expect(plateKey(c("plates/a.png", 480))).toBe(plateKey({ ...c("plates/a.png", 480), settings: { plate: "plates/a.png", fov_y: 50 } }));
    expect(plateKey(c("plates/a.png", 480))).not.toBe(plateKey(c("plates/b.png", 480)));
    expect(plateKey(c("plates/a.png", 480))).not.toBe(plateKey(c("plates/a.png", 481)));
    expect(plateKey(null)).toBe("");
  });

  it("composite export query, plate files", () => {
    // at the photo's own exposure: the view's is no part of the request
    expect(compositeQuery("zip")).toBe("/api/composite?format=zip");
    expect(compositeQuery("png")).toBe("/api/composite?format=png");
    for (const name of ["a.PNG", "b.jpg", "c.jpeg", "d.exr", "e.HDR"]) expect(isPlateFile(name)).toBe(true);
    expect(isPlateFile("x.tif")).toBe(false);
  });

});

describe("plate.pick requests", () => {
  const fakeApp = () => {
    const sent: unknown[] = [];
    let open = true;
    const app = { conn: { send: (m: unknown) => (open ? (sent.push(m), sent.length + 40) : -1) } } as unknown as App;
    return { app, sent, close: () => { open = false; } };
  };

  it("resolves on the plate.colour with its seq and rejects on its error", async () => {
    const { app, sent } = fakeApp();
    const picks = new PlatePicks(app);
    const a = picks.pick(3, 4, 2);
    const b = picks.pick(5, 6, 0);
    expect(sent).toEqual([{ type: "plate.pick", x: 3, y: 4, radius: 2 }, { type: "plate.pick", x: 5, y: 6, radius: 0 }]);
    picks.receive({ type: "plate.colour", seq: 99, color: [9, 9, 9] }); // someone else's
    picks.receive({ type: "plate.colour", seq: 42, color: [0.5, 0.25, 0.125] });
    picks.receive({ type: "error", seq: 41, message: "no plate" });
    await expect(b).resolves.toEqual([0.5, 0.25, 0.125]);
    await expect(a).rejects.toThrow("no plate");
  });

  it("rejects at once when not connected", async () => {
    const { app, close } = fakeApp();
    close();
    await expect(new PlatePicks(app).pick(1, 1, 1)).rejects.toThrow(/Not connected/);
  });
});
