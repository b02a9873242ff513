// The 3D view: WebGL2 renderer, camera, orbit controls, backdrop, PRT scene and overlays;
// plate mode in plateMode.ts. It renders on demand (requestRender coalesces into one
// animation frame, paced on a slow GPU: pacer.ts), never in a loop.

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { acceleratedRaycast, computeBoundsTree, disposeBoundsTree } from "three-mesh-bvh";
import type { Vec3 } from "../protocol.gen";
import type { PrtScene } from "../prt";
import { Background } from "./background";
import { StrokeOverlay } from "./overlay";
import { frameProbe, GpuPacer } from "./pacer";
import type { Rect } from "./plate";
import { PlateMode } from "./plateMode";

THREE.BufferGeometry.prototype.computeBoundsTree = computeBoundsTree;
THREE.BufferGeometry.prototype.disposeBoundsTree = disposeBoundsTree;
THREE.Mesh.prototype.raycast = acceleratedRaycast;

export interface Hit {
  point: Vec3;
  /** Distance from the eye to the hit point, world units. */
  distance: number;
  /** The unit shading normal there (interpolated from the vertices'), world, facing the eye. */
  normal: Vec3;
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
  readonly pacer: GpuPacer | null;
  private readonly raycaster = new THREE.Raycaster();
  private readonly afterRender: (() => void)[] = [];
  private sceneRadius = 1;
  /** Frames drawn so far, and what the last one showed (the tests' hooks read it). */
  readonly drawn = { frames: 0, exposure: Number.NaN, trail: 0, at: 0 };
  /** Told when a shader fails to compile (the view would be black or missing). */
  onShaderError: (message: string) => void = () => {};
  /** The camera lock changed (the session keeps store.cameraLocked in step). */
  onCameraLocked: (locked: boolean) => void = () => {};
  /** Plate mode: the photo as backdrop and ground, seen through the composite's camera. */
  readonly plate: PlateMode;
  private locked = false;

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
    this.pacer = gl instanceof WebGL2RenderingContext ? new GpuPacer(frameProbe(gl)) : null;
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
    const view = this;
    this.plate = new PlateMode({
      background: this.background, camera: this.camera, canvas: this.renderer.domElement,
      get prt() { return view.prt; },
      get eye() { return view.eye; },
      get target() { return view.target; },
      get cameraLocked() { return view.locked; },
      setView: (eye, target, fovY) => this.setView(eye, target, fovY),
      resize: () => this.resize(),
      requestRender: () => this.requestRender(),
    }, container);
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
    this.plate.apply(false);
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

  /** Locks the camera: orbit, pan and zoom do nothing, and the horizon handle hides. */
  setCameraLocked(locked: boolean): void {
    if (locked === this.locked) return;
    this.locked = locked;
    this.controls.enabled = !locked;
    this.plate.placeHorizon();
    this.onCameraLocked(locked);
  }

  get cameraLocked(): boolean {
    return this.locked;
  }

  /** The plate pixel under a client position in plate mode, else null (PlateMode.pixelAt). */
  platePixelAt(clientX: number, clientY: number): { x: number; y: number } | null {
    return this.plate.pixelAt(clientX, clientY, this.canvasRect());
  }

  /** The canvas' client rect (CSS pixels). */
  canvasRect(): Rect {
    const r = this.renderer.domElement.getBoundingClientRect();
    return { left: r.left, top: r.top, width: r.width, height: r.height };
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

  /** Draws the view in the next animation frame: at once after a quiet spell, else paced. */
  requestRender(): void {
    const quiet = this.pacer?.request() ?? true;
    if (this.frame) return;
    if (this.paceTimer) {
      if (!quiet) return;
      clearTimeout(this.paceTimer);
      this.paceTimer = 0;
    }
    this.schedule(quiet);
  }

  private schedule(now: boolean): void {
    const wait = now ? 0 : this.pacer?.waitMs() ?? 0;
    if (wait > 0) {
      this.paceTimer = setTimeout(() => { this.paceTimer = 0; this.schedule(false); }, wait);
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
    this.pacer?.frameStarted();
    this.renderer.setRenderTarget(null);
    this.renderer.clear();
    this.background.render(this.renderer, this.camera, this.plate.shown);
    this.renderer.render(this.scene, this.camera);
    this.pacer?.frameSubmitted();
    this.drawn.frames++;
    this.drawn.exposure = this.prt?.exposure ?? Number.NaN;
    this.drawn.trail = this.paintOverlay.count;
    this.drawn.at = performance.now();
    this.plate.placeHorizon();
    const callbacks = this.afterRender.splice(0);
    for (const fn of callbacks) fn();
  }

  /** Fills the container; in plate mode, the largest rect of the plate's aspect, centred. */
  private resize(): void {
    const w = Math.max(1, this.container.clientWidth);
    const h = Math.max(1, this.container.clientHeight);
    const style = this.renderer.domElement.style;
    const r = this.plate.canvasRect(w, h);
    if (r) {
      this.renderer.setSize(r.width, r.height, true);
      Object.assign(style, { position: "absolute", left: `${r.left}px`, top: `${r.top}px` });
      this.camera.aspect = r.aspect;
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
    const local = hit.normal ?? hit.face?.normal ?? new THREE.Vector3(0, 1, 0);
    const normal = local.clone().applyMatrix3(new THREE.Matrix3().getNormalMatrix(hit.object.matrixWorld)).normalize();
    if (normal.dot(this.raycaster.ray.direction) > 0) normal.negate();
    return { point: hit.point.toArray() as Vec3, distance: hit.distance, normal: normal.toArray() as Vec3 };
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

  /** Every vertex's linear radiance towards the camera; `fresh`: the radiance pass is run
   * again first (else its texels are read as the last frame left them, if current). */
  readbackRadiance(fresh = true): Float32Array {
    if (!this.prt) throw new Error("no scene yet");
    this.camera.updateMatrixWorld();
    return this.prt.readbackRadiance(this.renderer, this.camera, fresh);
  }
}
