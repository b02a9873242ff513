import { describe, expect, it } from "vitest";
import type { App } from "../../src/app";
import type { StateMessage, Vec3 } from "../../src/protocol.gen";
import { Store } from "../../src/store";
import { LightTool, lightAddMessage, lightDragMessage, lightPlaceMessage, presetMessage } from "../../src/tools/light";
import { placedDirection, type V3 } from "../../src/tools/lightMath";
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

describe("the light tool on the model", () => {
  const selectedLight = {
    id: "l1", name: "Light 1", hidden: false, match: false, shape: "rectangle" as const, centre: [0, 0, 1] as V3, size: 0.5, aspect: 1,
    rotation: 0, softness: 0, colour: [1, 1, 1] as V3, intensity: 1,
  };

  /** A LightTool on a fake page: the model is hit everywhere, its normal tilting with x. */
  function setup(selected: boolean) {
    const frames: FrameRequestCallback[] = [];
    globalThis.requestAnimationFrame = (fn) => { frames.push(fn); return frames.length; };
    globalThis.cancelAnimationFrame = () => undefined;
    const store = new Store();
    store.state = { lights: selected ? [selectedLight] : [], strokes: [] } as unknown as StateMessage;
    if (selected) store.selected = "l1";
    const sent: Record<string, unknown>[] = [];
    const live: Record<string, unknown>[] = []; // conn.send: light.drag, preview.drop
    const drags: unknown[] = [];
    store.on("lightDrag", (d) => drags.push(d));
    const hitAt = (x: number) => ({ point: [x / 100, 0.4, 0.5] as Vec3, normal: [Math.sin(x / 100), 0, Math.cos(x / 100)] as Vec3 });
    const app = {
      store,
      conn: {
        request: (m: Record<string, unknown>) => { sent.push(m); return { seq: sent.length, reply: Promise.resolve({ type: "ack", seq: 0, id: "l2" }) }; },
        send: (m: Record<string, unknown>) => { live.push(m); return live.length; },
      },
      view: { raycast: (x: number) => hitAt(x), eye: [0, 0.4, 3] as V3 },
      messages: { info: () => undefined },
      fail: (err: unknown) => { throw err; },
    } as unknown as App;
    const tool = new LightTool(app);
    const ev = (x: number, extra: Partial<PointerEvent> = {}) => ({ clientX: x, clientY: 100, shiftKey: false, ...extra }) as PointerEvent;
    return { tool, sent, live, drags, hitAt, ev, store, frames };
  }

  it("a drag with a light selected re-places it once, at the release, by the tool's method", () => {
    const { tool, sent, live, drags, hitAt, ev } = setup(true);
    tool.down(ev(10));
    for (const x of [12, 20, 30, 40]) tool.move(ev(x));
    expect(sent).toEqual([]); // nothing recorded while it moves
    tool.up(ev(50));
    expect(sent).toEqual([lightPlaceMessage("l1", { method: "reflection", shape: "rectangle" }, hitAt(50), [0, 0.4, 3])]);
    // the map canvas was shown it on the way, and where it lands
    const last = drags.at(-1) as { id: string; centre: V3; released: boolean };
    expect(last.released).toBe(true);
    expect(last.centre).toEqual(placedDirection("reflection", hitAt(50).point, hitAt(50).normal, [0, 0.4, 3]));
    expect(drags.some((d) => (d as { released: boolean }).released === false)).toBe(true);
    // shown live on the way: the newest point of the frame as light.drag, recorded nowhere
    expect(live).toEqual([lightDragMessage("l1", { method: "reflection", shape: "rectangle" }, hitAt(50), [0, 0.4, 3])]);
    fits(live[0], defs.LightDrag);
    fits((live[0] as { place: object }).place, defs.LightPlacement);
  });

  it("a click adds a light even with one selected; Shift+click re-places the selected one", () => {
    const { tool, sent, hitAt, ev } = setup(true);
    tool.down(ev(10));
    tool.move(ev(12)); // under DRAG_PX: still a click
    tool.up(ev(12));
    expect(sent).toEqual([lightAddMessage({ method: "reflection", shape: "rectangle" }, hitAt(10), [0, 0.4, 3])]);
    tool.down(ev(30, { shiftKey: true }));
    tool.up(ev(30));
    expect(sent[1]).toEqual(lightPlaceMessage("l1", { method: "reflection", shape: "rectangle" }, hitAt(30), [0, 0.4, 3]));
  });

  it("with no light selected a press adds one at once; a cancelled drag sends nothing", () => {
    const none = setup(false);
    none.tool.down(none.ev(10));
    expect(none.sent.map((m) => m.type)).toEqual(["light.add"]);
    const { tool, sent, live, drags, ev, frames } = setup(true);
    tool.down(ev(10));
    tool.move(ev(40));
    frames.splice(0).forEach((fn) => fn(0)); // a frame: the drag is shown live
    expect(live.map((m) => m.type)).toEqual(["light.drag"]);
    tool.cancel();
    tool.up(ev(40));
    expect(sent).toEqual([]);
    expect(live.map((m) => m.type)).toEqual(["light.drag", "preview.drop"]); // back to the committed lights
    expect(drags.at(-1)).toBeNull();
  });
});
