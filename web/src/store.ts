// The page's state: the latest server messages plus the user's local choices (tool, brush,
// exposure, selection). Modules subscribe to named events; nothing else is shared.

import type { LightingFrame, LightMethod, LightShape, LightState, Progress, SceneFrame, StateMessage, StrokeState, Vec3 } from "./protocol.gen";
import type { DecodedArray, DecodedArrays } from "./net/frames";
import type { ToolId } from "./keys";
import type { ConnectionStatus } from "./net/connection";
import type { BackdropMode } from "./view/background";
import { colourWithIntensity, type RGB } from "./colour";

export interface Events {
  state: StateMessage;
  scene: { frame: SceneFrame; arrays: DecodedArrays };
  lighting: { frame: LightingFrame; arrays: DecodedArrays };
  progress: Progress;
  connection: { status: ConnectionStatus; detail: string };
  tool: ToolId;
  brush: BrushSettings;
  exposure: number;
  backdrop: BackdropMode;
  selection: string | null;
  cameraLocked: boolean;
  lightTool: LightToolSettings;
  /** Where the surface point under the light tool's cursor sends a light (world), or null. */
  lightMarker: Vec3 | null;
  /** A light the light tool drags on the model: where it would go now (world); released:
   * sent, shown there until the state that answers it. null: none (cancelled or failed). */
  lightDrag: { id: string; centre: Vec3; released: boolean } | null;
  /** The stroke whose region the pointer is over on the map canvas, or null. */
  mapHover: string | null;
}

/** The light tool's choices: how a click places the light, and its shape. */
export interface LightToolSettings {
  method: LightMethod;
  shape: LightShape;
}

export interface BrushSettings {
  hex: string;
  intensity: number;
  radiusPx: number;
}

type Handler<T> = (value: T) => void;

export class Store {
  state: StateMessage | null = null;
  scene: { frame: SceneFrame; arrays: DecodedArrays } | null = null;
  lighting: { frame: LightingFrame; coeffs: Float32Array; env: DecodedArray | null; arrays: DecodedArrays } | null = null;
  lightingFrames = 0;
  /** The revision whose lights are shown: a lighting frame's, or a later change that kept the lights. */
  lightsRevision = -1;
  tool: ToolId = "diffuse";
  brush: BrushSettings = { hex: "#ffffff", intensity: 1, radiusPx: 20 };
  exposure = 0;
  backdrop: BackdropMode = "env";
  selected: string | null = null;
  /** Orbit, pan and zoom are off (painting still works), e.g. while matching a photo. */
  cameraLocked = false;
  lightTool: LightToolSettings = { method: "reflection", shape: "rectangle" };
  private handlers = new Map<keyof Events, Handler<never>[]>();

  on<K extends keyof Events>(name: K, fn: Handler<Events[K]>): void {
    const list = this.handlers.get(name) ?? [];
    list.push(fn as Handler<never>);
    this.handlers.set(name, list);
  }

  emit<K extends keyof Events>(name: K, value: Events[K]): void {
    for (const fn of this.handlers.get(name) ?? []) (fn as Handler<Events[K]>)(value);
  }

  /** The brush colour sent with strokes: linear(hex) x intensity. */
  get colour(): RGB {
    return colourWithIntensity(this.brush.hex, this.brush.intensity);
  }

  setBrush(changes: Partial<BrushSettings>): void {
    this.brush = { ...this.brush, ...changes };
    this.emit("brush", this.brush);
  }

  setTool(tool: ToolId): void {
    this.tool = tool;
    this.emit("tool", tool);
  }

  setExposure(stops: number): void {
    this.exposure = Math.max(-10, Math.min(10, stops));
    this.emit("exposure", this.exposure);
  }

  setBackdrop(mode: BackdropMode): void {
    this.backdrop = mode;
    this.emit("backdrop", mode);
  }

  setCameraLocked(locked: boolean): void {
    this.cameraLocked = locked;
    this.emit("cameraLocked", locked);
  }

  select(id: string | null): void {
    this.selected = id;
    this.emit("selection", id);
  }

  stroke(id: string | null): StrokeState | null {
    return this.state?.strokes.find((s) => s.id === id) ?? null;
  }

  light(id: string | null): LightState | null {
    return this.state?.lights?.find((l) => l.id === id) ?? null;
  }

  setLightTool(changes: Partial<LightToolSettings>): void {
    this.lightTool = { ...this.lightTool, ...changes };
    this.emit("lightTool", this.lightTool);
  }
}
