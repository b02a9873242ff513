// The 3D view: WebGL2 renderer, camera, orbit controls, backdrop, PRT scene and overlays.
// It renders on demand (requestRender coalesces into one animation frame), never in a loop.

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { acceleratedRaycast, computeBoundsTree, disposeBoundsTree } from "three-mesh-bvh";
import type { CompositeSettings, CompositeState, Vec3 } from "../protocol.gen";
import type { PrtScene } from "../prt";
import { Background } from "./background";
import { HorizonHandle } from "./horizon";
import { StrokeOverlay } from "./overlay";
import { GpuPacer } from "./pacer";
import { fitPlate, platePixel, type Rect } from "./plate";
import { horizonFraction, pitchForHorizon, plateCamera, viewPitch, withTilt } from "./plateCamera";

THREE.BufferGeometry.prototype.computeBoundsTree = computeBoundsTree;
THREE.BufferGeometry.prototype.disposeBoundsTree = disposeBoundsTree;
THREE.Mesh.prototype.raycast = acceleratedRaycast;

export interface Hit {
  point: Vec3;
  /** Distance from the eye to the hit point, world units. */
  distance: number;
}

/** True on a CPU rasteriser (SwiftShader, llvmpipe), where multisampling costs more than it is worth. */
function softwareRenderer(): boolean {
  const gl = document.createElement("canvas").getContext("webgl2");
  if (!gl) return false;
  const info = gl.getExtension("WEBGL_debug_renderer_info");
  const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  gl.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|software/i.test(name);
}

/** What the left button does: the active tool's own handling, or orbiting. */
export type LeftButton = "tool" | "orbit";

export class Viewport {
  readonly renderer: THREE.WebGLRenderer;
  readonly camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  readonly controls: OrbitControls;
  readonly scene = new THREE.Scene();
  readonly background = new Background();
  readonly paintOverlay = new StrokeOverlay(0.6);
  readonly selectionOverlay = new StrokeOverlay(0.28);
  prt: PrtScene | null = null;
  private frame = 0;
  private paceTimer: ReturnType<typeof setTimeout> | 0 = 0;
  private readonly pacer: GpuPacer | null;
  private readonly raycaster = new THREE.Raycaster();
  private readonly afterRender: (() => void)[] = [];
  private sceneRadius = 1;
  /** Told when a shader fails to compile (the view would be black or missing). */
  onShaderError: (message: string) => void = () => {};
  /** The camera lock changed (the session keeps store.cameraLocked in step). */
  onCameraLocked: (locked: boolean) => void = () => {};
  /** Plate mode began (true) or ended (false). */
  onPlateMode: (on: boolean) => void = () => {};
  /** The horizon handle was released: the settings with the new tilt, to send as composite.set. */
  onHorizonCommit: (settings: CompositeSettings) => void = () => {};
  private composite: CompositeState | null = null;
  private compositeKey = "";
  private plateOn = false;
  private locked = false;
  private readonly horizon: HorizonHandle;

  constructor(readonly container: HTMLElement) {
    this.renderer = new THREE.WebGLRenderer({ antialias: !softwareRenderer(), preserveDrawingBuffer: false, powerPreference: "high-performance" });
    if (!this.renderer.capabilities.isWebGL2) throw new Error("This browser has no WebGL2; the designer needs it.");
    this.renderer.outputColorSpace = THREE.SRGBColorSpace;
    this.renderer.toneMapping = THREE.NoToneMapping;
    this.renderer.autoClear = false;
    this.renderer.setPixelRatio(Math.min(2, window.devicePixelRatio || 1));
    this.renderer.domElement.dataset.testid = "viewport-canvas";
    this.renderer.domElement.tabIndex = 0;
    container.prepend(this.renderer.domElement);
    this.raycaster.firstHitOnly = true;
    const gl = this.renderer.getContext();
    this.pacer = gl instanceof WebGL2RenderingContext ? new GpuPacer(gl) : null;
    this.renderer.debug.onShaderError = (gl, program, vs, fs) => {
      const log = [gl.getProgramInfoLog(program), gl.getShaderInfoLog(vs), gl.getShaderInfoLog(fs)].filter(Boolean).join("\n").trim();
      console.error(`envpaint: a viewport shader failed to compile\n${log}`);
      const first = log.split("\n").find((l) => /error/i.test(l)) ?? log.split("\n")[0] ?? "";
      this.onShaderError(`The viewport's shader failed to compile on this browser (${first.trim()}).`);
    };

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = false; // damping needs a render loop
    this.controls.zoomToCursor = true;
    this.controls.addEventListener("change", () => this.requestRender());
    // OrbitControls stops taking the context menu while disabled (a locked camera): keep it off
    this.renderer.domElement.addEventListener("contextmenu", (e) => e.preventDefault());
    this.setLeftButton("tool");

    this.scene.add(this.paintOverlay.object, this.selectionOverlay.object);
    this.horizon = new HorizonHandle(container, this.renderer.domElement);
    this.horizon.onDrag = (f) => this.dragHorizon(f);
    this.horizon.onRelease = (f) => {
      const settings = this.dragHorizon(f);
      if (settings) this.onHorizonCommit(settings);
    };
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  /** Brush tools paint with the left button; then right orbits and middle pans. */
  setLeftButton(mode: LeftButton): void {
    this.controls.mouseButtons = {
      LEFT: mode === "orbit" ? THREE.MOUSE.ROTATE : null,
      MIDDLE: THREE.MOUSE.PAN,
      RIGHT: THREE.MOUSE.ROTATE,
    };
  }

  /** Replaces the shaded scene (a new scene frame): BVH for picking, framing of near/far. */
  setPrt(prt: PrtScene): void {
    if (this.prt) {
      this.scene.remove(this.prt.group);
      this.prt.dispose();
    }
    this.prt = prt;
    this.scene.add(prt.group);
    this.applyPlate(false);
    const box = new THREE.Box3();
    for (const mesh of prt.meshes) {
      mesh.geometry.computeBoundsTree();
      mesh.geometry.computeBoundingBox();
      box.union(mesh.geometry.boundingBox!.clone().applyMatrix4(mesh.matrixWorld));
    }
    const sphere = box.getBoundingSphere(new THREE.Sphere());
    this.sceneRadius = Math.max(1e-3, sphere.radius);
    this.updateClipping();
    this.requestRender();
  }

  setView(eye: Vec3, target: Vec3, fovY: number): void {
    this.camera.position.set(...eye);
    this.camera.fov = fovY;
    this.controls.target.set(...target);
    this.controls.update();
    this.updateClipping();
    this.requestRender();
  }

  /** The plate's display image (GET /api/plate), or null to drop it. */
  setPlate(image: ImageBitmap | HTMLImageElement | HTMLCanvasElement | null): void {
    this.background.setPlate(image);
    this.applyPlate(false);
  }

  /** The state's composite (null: none). In plate mode a new matched camera is applied at once;
   * `force` applies it even when it did not change (a project was just opened). */
  setComposite(c: CompositeState | null, force = false): void {
    const key = c ? JSON.stringify([c.camera, c.width, c.height]) : "";
    const changed = key !== this.compositeKey;
    this.composite = c;
    this.compositeKey = key;
    this.applyPlate(changed || force);
  }

  /** Backdrop mode changed (plate mode needs "photo"). */
  setBackdrop(mode: "env" | "grey" | "photo"): void {
    this.background.setMode(mode);
    this.applyPlate(false);
  }

  /** Plate mode: the photo backdrop with a composite and the plate's image. */
  get plateMode(): boolean {
    return this.background.mode === "photo" && this.composite !== null && this.background.plateTexture !== null;
  }

  get compositeState(): CompositeState | null {
    return this.composite;
  }

  /** Locks the camera: orbit, pan and zoom do nothing, and the horizon handle hides. */
  setCameraLocked(locked: boolean): void {
    if (locked === this.locked) return;
    this.locked = locked;
    this.controls.enabled = !locked;
    this.placeHorizon();
    this.onCameraLocked(locked);
  }

  get cameraLocked(): boolean {
    return this.locked;
  }

  /** The plate pixel (column, row from the top, centres at integers, true size) under a
   * client position in plate mode, else null. */
  platePixelAt(clientX: number, clientY: number): { x: number; y: number } | null {
    if (!this.plateMode || !this.composite) return null;
    return platePixel(clientX, clientY, this.canvasRect(), this.composite.width, this.composite.height);
  }

  /** The canvas' client rect (CSS pixels). */
  canvasRect(): Rect {
    const r = this.renderer.domElement.getBoundingClientRect();
    return { left: r.left, top: r.top, width: r.width, height: r.height };
  }

  /** The horizon handle's row as a fraction of the canvas height, or null when it is hidden. */
  get horizonRow(): number | null {
    return this.horizon.row;
  }

  private applyPlate(cameraChanged: boolean): void {
    const was = this.plateOn;
    const on = this.plateMode;
    this.plateOn = on;
    this.prt?.setPlate(on ? this.background.plateTexture : null, on && this.composite!.shadowCatcher);
    if (on !== was || (on && cameraChanged)) this.resize();
    if (on && (cameraChanged || !was) && !this.horizon.active) {
      const cam = this.composite!.camera;
      this.setView(cam.eye, cam.target, cam.fov_y);
    }
    if (on !== was) this.onPlateMode(on);
    this.placeHorizon();
    this.requestRender();
  }

  /** Moves the camera to the pitch that puts the horizon at `fraction`; the settings with it. */
  private dragHorizon(fraction: number): CompositeSettings | null {
    if (!this.plateMode || this.locked || !this.composite) return null;
    const base = this.composite.camera;
    const tilt = pitchForHorizon(fraction, this.camera.fov);
    const settings = withTilt(this.composite.settings, tilt);
    try {
      const cam = plateCamera(settings, base);
      this.setView(cam.eye, cam.target, cam.fov_y);
    } catch {
      return null; // a camera looking straight down: keep the view
    }
    return settings;
  }

  private placeHorizon(): void {
    const canvas = this.renderer.domElement;
    const rect = { left: canvas.offsetLeft, top: canvas.offsetTop, width: canvas.clientWidth, height: canvas.clientHeight };
    const show = this.plateOn && !this.locked;
    this.horizon.place(rect, show ? horizonFraction(viewPitch(this.eye, this.target), this.camera.fov) : null);
  }

  get eye(): Vec3 {
    return this.camera.position.toArray() as Vec3;
  }

  get target(): Vec3 {
    return this.controls.target.toArray() as Vec3;
  }

  private updateClipping(): void {
    const d = this.camera.position.distanceTo(this.controls.target) + this.sceneRadius;
    this.camera.near = Math.max(1e-4, d * 1e-3);
    this.camera.far = Math.max(d * 20, this.sceneRadius * 20);
    this.camera.updateProjectionMatrix();
  }

  requestRender(): void {
    if (this.frame || this.paceTimer) return;
    const wait = this.pacer?.waitMs() ?? 0;
    if (wait > 0) {
      this.paceTimer = setTimeout(() => { this.paceTimer = 0; this.requestRender(); }, wait);
      return;
    }
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.renderNow();
    });
  }

  /** Runs `fn` once after the next render (used to time stroke → drawn frame). */
  onNextRender(fn: () => void): void {
    this.afterRender.push(fn);
  }

  renderNow(): void {
    if (this.frame) { cancelAnimationFrame(this.frame); this.frame = 0; }
    if (this.paceTimer) { clearTimeout(this.paceTimer); this.paceTimer = 0; }
    this.updateClipping();
    this.camera.updateMatrixWorld();
    this.renderer.setRenderTarget(null);
    this.renderer.clear();
    this.background.render(this.renderer, this.camera, this.plateOn);
    this.renderer.render(this.scene, this.camera);
    this.pacer?.frameSubmitted();
    this.placeHorizon();
    const callbacks = this.afterRender.splice(0);
    for (const fn of callbacks) fn();
  }

  /** Fills the container; in plate mode, the largest rect of the plate's aspect, centred. */
  private resize(): void {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    const style = this.renderer.domElement.style;
    if (this.plateOn && this.composite) {
      const { width, height } = this.composite;
      const r = fitPlate(w, h, width, height);
      this.renderer.setSize(r.width, r.height, true);
      Object.assign(style, { position: "absolute", left: `${r.left}px`, top: `${r.top}px` });
      this.camera.aspect = width / height; // the engine's camera: exactly the plate's aspect
    } else {
      this.renderer.setSize(w, h, true);
      Object.assign(style, { position: "", left: "", top: "" });
      this.camera.aspect = w / h;
    }
    this.camera.updateProjectionMatrix();
    this.renderNow(); // a resize clears the drawing buffer: redraw at once
  }

  /** Canvas height in CSS pixels (the unit of the brush radius). */
  get heightPx(): number {
    return this.renderer.domElement.clientHeight;
  }

  /** The first surface under a client (CSS pixel) position, or null. */
  raycast(clientX: number, clientY: number): Hit | null {
    if (!this.prt) return null;
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    this.camera.updateMatrixWorld();
    this.raycaster.setFromCamera(ndc, this.camera);
    const hits = this.raycaster.intersectObjects(this.prt.meshes.filter((m) => m.visible), false);
    if (hits.length === 0) return null;
    const hit = hits.reduce((a, b) => (b.distance < a.distance ? b : a));
    return { point: hit.point.toArray() as Vec3, distance: hit.distance };
  }

  /** Client (CSS pixel) coordinates of a world point. */
  worldToScreen(p: Vec3): [number, number] {
    this.camera.updateMatrixWorld();
    const v = new THREE.Vector3(...p).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return [rect.left + ((v.x + 1) / 2) * rect.width, rect.top + ((1 - v.y) / 2) * rect.height];
  }

  /** A PNG of the view as it is now (renders first, so the drawing buffer holds the frame). */
  screenshot(): Promise<Blob> {
    this.renderNow();
    return new Promise((resolve, reject) => {
      this.renderer.domElement.toBlob((blob) => (blob ? resolve(blob) : reject(new Error("The browser could not encode the screenshot."))), "image/png");
    });
  }

  readbackRadiance(): Float32Array {
    if (!this.prt) throw new Error("no scene yet");
    this.camera.updateMatrixWorld();
    return this.prt.readbackRadiance(this.renderer, this.camera);
  }
}
