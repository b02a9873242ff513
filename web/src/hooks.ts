// window.envpaint: read-only views of the page for end-to-end tests (web/README.md lists them).

import type { App } from "./app";
import type { StateMessage, Vec3 } from "./protocol.gen";

export interface Hooks {
  readonly state: StateMessage | null;
  readonly revision: number;
  readonly lightingRevision: number;
  readonly lightingFrames: number;
  readonly ready: boolean;
  readonly timings: App["timings"];
  readonly tool: string;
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
}

export function installHooks(app: App, isReady: () => boolean, setCamera: (eye: Vec3, target: Vec3, fov: number) => void): Hooks {
  const { store, view } = app;
  const hooks: Hooks = {
    get state() { return store.state; },
    get revision() { return store.state?.revision ?? -1; },
    get lightingRevision() { return store.lightsRevision; },
    get lightingFrames() { return store.lightingFrames; },
    get ready() { return isReady(); },
    get timings() { return app.timings; },
    get tool() { return store.tool; },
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
  };
  (window as unknown as { envpaint: Hooks }).envpaint = hooks;
  return hooks;
}
