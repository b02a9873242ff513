import { beforeAll, describe, expect, it } from "vitest";
import * as THREE from "three";
import type { CompositeState, Vec3 } from "../../src/protocol.gen";
import type { Background, BackdropMode } from "../../src/view/background";
import { PlateMode, type PlateView } from "../../src/view/plateMode";

/** Just enough of the DOM for the horizon handle's elements (tests run in node). */
function fakeElement(): Record<string, unknown> {
  return { dataset: {}, style: {}, hidden: false, append() {}, addEventListener() {}, releasePointerCapture() {} };
}

beforeAll(() => {
  (globalThis as unknown as { document: unknown }).document = { createElement: fakeElement };
});

const composite = (eye: Vec3 = [0, 1, 4]): CompositeState => ({
  settings: { plate: "plates/a.png", fov_y: 30 }, width: 480, height: 320,
  camera: { eye, target: [0, 0.5, 0], fov_y: 30 }, shadowCatcher: true,
});

function rig() {
  const bg = { mode: "env" as BackdropMode, plateTexture: null as THREE.Texture | null };
  const background = {
    get mode() { return bg.mode; },
    get plateTexture() { return bg.plateTexture; },
    setMode(m: BackdropMode) { bg.mode = m; },
    setPlate(image: unknown) { bg.plateTexture = image ? new THREE.Texture() : null; },
  } as unknown as Background;
  const calls = { resize: 0, views: [] as Vec3[], plates: [] as [boolean, boolean][] };
  const prt = { setPlate: (t: THREE.Texture | null, shadow: boolean) => calls.plates.push([t !== null, shadow]) };
  const camera = new THREE.PerspectiveCamera(30, 1.5, 0.01, 100);
  const view: PlateView = {
    background, camera, prt: prt as never,
    canvas: { offsetLeft: 0, offsetTop: 0, clientWidth: 900, clientHeight: 600, getBoundingClientRect: () => ({ top: 0, height: 600 }) } as never,
    eye: [0, 1, 4], target: [0, 0.5, 0], cameraLocked: false,
    setView: (eye) => { calls.views.push(eye); },
    resize: () => { calls.resize++; },
    requestRender: () => {},
  };
  const plate = new PlateMode(view, fakeElement() as never);
  const changes: boolean[] = [];
  plate.onChange = (on) => changes.push(on);
  return { plate, calls, changes };
}

describe("PlateMode", () => {
  it("is on with the photo backdrop, a composite and the plate's image, and only then", () => {
    const { plate, calls, changes } = rig();
    plate.setComposite(composite());
    plate.setImage({} as never);
    expect(plate.active).toBe(false); // backdrop still "env"
    plate.setBackdrop("photo");
    expect(plate.active && plate.shown).toBe(true);
    expect(changes).toEqual([true]);
    expect(calls.views).toEqual([[0, 1, 4]]); // the matched camera, at once
    expect(calls.plates.at(-1)).toEqual([true, true]); // the ground shows the plate, with the shadow
    plate.setBackdrop("grey");
    expect(plate.shown).toBe(false);
    expect(changes).toEqual([true, false]);
    expect(calls.plates.at(-1)).toEqual([false, false]);
  });

  it("lays the canvas out at the plate's aspect, and maps client positions to plate pixels", () => {
    const { plate } = rig();
    expect(plate.canvasRect(1000, 500)).toBeNull();
    expect(plate.pixelAt(10, 10, { left: 0, top: 0, width: 480, height: 320 })).toBeNull();
    plate.setComposite(composite());
    plate.setImage({} as never);
    plate.setBackdrop("photo");
    const r = plate.canvasRect(1000, 500)!;
    expect(r.aspect).toBe(1.5);
    expect([r.width, r.height, r.left, r.top]).toEqual([750, 500, 125, 0]);
    expect(plate.pixelAt(17.5, 5.5, { left: 0, top: 0, width: 480, height: 320 })).toEqual({ x: 17, y: 5 });
  });

  it("a new matched camera moves the view; the same one again does not, unless forced", () => {
    const { plate, calls } = rig();
    plate.setImage({} as never);
    plate.setBackdrop("photo");
    plate.setComposite(composite());
    expect(calls.views.length).toBe(1);
    plate.setComposite(composite());
    expect(calls.views.length).toBe(1);
    plate.setComposite(composite(), true); // a project was just opened
    expect(calls.views.length).toBe(2);
    plate.setComposite(composite([1, 1, 4]));
    expect(calls.views.at(-1)).toEqual([1, 1, 4]);
  });
});
