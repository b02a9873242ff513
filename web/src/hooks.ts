// window.envpaint: read-only views of the page for end-to-end tests (web/README.md lists them).

import type { App } from "./app";
import type { StateMessage, Vec3 } from "./protocol.gen";
import type { MapCanvas } from "./ui/mapCanvas";
import type { GpuPacer } from "./view/pacer";

export interface Hooks {
  readonly state: StateMessage | null;
  readonly revision: number;
  readonly lightingRevision: number;
  readonly lightingFrames: number;
  readonly ready: boolean;
  readonly timings: App["timings"];
  readonly tool: string;
  readonly exposure: number;
  /** Frames the view drew; the exposure and the stroke trail's dots the last one showed;
   * when it was drawn (performance.now()). */
  frames(): { frames: number; exposure: number; trail: number; at: number };
  /** The dots of the stroke being painted now (drawn or not). */
  trail(): number;
  /** How the view paces itself: its probe, a frame in flight, the last frame's GPU time, the rest left (ms). */
  pacer(): GpuPacer["state"] | null;
  coeffs(): Float32Array;
  env(): Float32Array;
  envShape(): number[];
  worldToScreen(p: Vec3): [number, number];
  setCamera(eye: Vec3, target: Vec3, fov?: number): void;
  cameraEye(): Vec3;
  cameraTarget(): Vec3;
  renderOnce(): void;
  readbackRadiance(): Float32Array;
  vertexPositions(): Float32Array;
  plateMode(): boolean;
  canvasRect(): { left: number; top: number; width: number; height: number };
  camera(): { eye: Vec3; target: Vec3; fov_y: number; aspect: number };
  platePixelAt(clientX: number, clientY: number): { x: number; y: number } | null;
  horizonRow(): number | null;
  cameraLocked(): boolean;
  groundWithout(): [number, number, number] | null;
  /** Whether the base HDRI's fixed layer is shown (a 'fixed' frame at the lights' rotation). */
  fixedVisible(): boolean;
  readPixels(): { width: number; height: number; rgba: string };
  /** Client position of a world direction on the Lights panel's map canvas. */
  mapToScreen(d: Vec3): [number, number];
  /** The light tool's hover marker on the map (world direction), or null. */
  lightMarker(): Vec3 | null;
}

function base64(bytes: Uint8Array): string {
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

export function installHooks(app: App, isReady: () => boolean, setCamera: (eye: Vec3, target: Vec3, fov: number) => void, map: MapCanvas): Hooks {
  const { store, view } = app;
  let marker: Vec3 | null = null;
  store.on("lightMarker", (d) => { marker = d; });
  const hooks: Hooks = {
    get state() { return store.state; },
    get revision() { return store.state?.revision ?? -1; },
    get lightingRevision() { return store.lightsRevision; },
    get lightingFrames() { return store.lightingFrames; },
    get ready() { return isReady(); },
    get timings() { return app.timings; },
    get tool() { return store.tool; },
    get exposure() { return store.exposure; },
    frames: () => ({ ...view.drawn }),
    trail: () => view.paintOverlay.count,
    pacer: () => view.pacer?.state ?? null,
    coeffs: () => new Float32Array(store.lighting?.coeffs ?? []),
    env: () => new Float32Array(store.lighting?.env?.data ?? []),
    envShape: () => [...(store.lighting?.env?.shape ?? [])],
    worldToScreen: (p) => view.worldToScreen(p),
    setCamera: (eye, target, fov = view.camera.fov) => setCamera(eye, target, fov),
    cameraEye: () => view.eye,
    cameraTarget: () => view.target,
    renderOnce: () => view.renderNow(),
    readbackRadiance: () => new Float32Array(view.readbackRadiance()),
    vertexPositions: () => new Float32Array(store.scene?.arrays.positions?.data ?? []),
    plateMode: () => view.plate.active,
    canvasRect: () => view.canvasRect(),
    camera: () => ({ eye: view.eye, target: view.target, fov_y: view.camera.fov, aspect: view.camera.aspect }),
    platePixelAt: (x, y) => view.platePixelAt(x, y),
    horizonRow: () => view.plate.horizonRow,
    cameraLocked: () => store.cameraLocked,
    groundWithout: () => view.prt?.groundWithout() ?? null,
    fixedVisible: () => view.prt?.fixedVisible ?? false,
    mapToScreen: (d) => map.toClient(d),
    lightMarker: () => marker,
    readPixels: () => {
      // render and read in the same task: the drawing buffer still holds the frame
      view.renderNow();
      const gl = view.renderer.getContext();
      const width = gl.drawingBufferWidth, height = gl.drawingBufferHeight;
      const data = new Uint8Array(width * height * 4);
      gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, data);
      const rows = new Uint8Array(data.length); // top row first, as an image
      for (let y = 0; y < height; y++) rows.set(data.subarray((height - 1 - y) * width * 4, (height - y) * width * 4), y * width * 4);
      return { width, height, rgba: base64(rows) };
    },
  };
  (window as unknown as { envpaint: Hooks }).envpaint = hooks;
  return hooks;
}
