// Plate mode: with the photo backdrop, a composite and the plate's image, the view is the
// composite's matched camera at the plate's aspect, the ground shows the plate (darkened by
// the object's shadow) and the horizon handle sets the camera's tilt.

import type * as THREE from "three";
import type { CompositeSettings, CompositeState, Vec3 } from "../protocol.gen";
import type { PrtScene } from "../prt";
import type { Background, BackdropMode } from "./background";
import { HorizonHandle } from "./horizon";
import { fitPlate, platePixel, type Rect } from "./plate";
import { horizonFraction, pitchForHorizon, plateCamera, viewPitch, withTilt } from "./plateCamera";

/** What plate mode needs of the viewport. */
export interface PlateView {
  readonly background: Background;
  readonly prt: PrtScene | null;
  readonly camera: THREE.PerspectiveCamera;
  readonly canvas: HTMLCanvasElement;
  readonly eye: Vec3;
  readonly target: Vec3;
  readonly cameraLocked: boolean;
  setView(eye: Vec3, target: Vec3, fovY: number): void;
  /** Lays the canvas out again (plate mode changes its rect) and redraws. */
  resize(): void;
  requestRender(): void;
}

export class PlateMode {
  /** Plate mode began (true) or ended (false). */
  onChange: (on: boolean) => void = () => {};
  /** The horizon handle was released: the settings with the new tilt, to send as composite.set. */
  onHorizonCommit: (settings: CompositeSettings) => void = () => {};
  private composite: CompositeState | null = null;
  private compositeKey = "";
  private on = false;
  private readonly horizon: HorizonHandle;

  constructor(private readonly view: PlateView, container: HTMLElement) {
    this.horizon = new HorizonHandle(container, view.canvas);
    this.horizon.onDrag = (f) => this.dragHorizon(f);
    this.horizon.onRelease = (f) => {
      const settings = this.dragHorizon(f);
      if (settings) this.onHorizonCommit(settings);
    };
  }

  /** The plate's display image (GET /api/plate), or null to drop it. */
  setImage(image: ImageBitmap | HTMLImageElement | HTMLCanvasElement | null): void {
    this.view.background.setPlate(image);
    this.apply(false);
  }

  /** The state's composite (null: none). In plate mode a new matched camera is applied at once;
   * `force` applies it even when it did not change (a project was just opened). */
  setComposite(c: CompositeState | null, force = false): void {
    const key = c ? JSON.stringify([c.camera, c.width, c.height]) : "";
    const changed = key !== this.compositeKey;
    this.composite = c;
    this.compositeKey = key;
    this.apply(changed || force);
  }

  /** Backdrop mode changed (plate mode needs "photo"). */
  setBackdrop(mode: BackdropMode): void {
    this.view.background.setMode(mode);
    this.apply(false);
  }

  /** Plate mode: the photo backdrop with a composite and the plate's image. */
  get active(): boolean {
    const bg = this.view.background;
    return bg.mode === "photo" && this.composite !== null && bg.plateTexture !== null;
  }

  /** Plate mode as the view shows it now (set by apply). */
  get shown(): boolean {
    return this.on;
  }

  get compositeState(): CompositeState | null {
    return this.composite;
  }

  /** In plate mode, the canvas rect inside a width x height container: the largest of the
   * plate's aspect, centred; else null (the canvas fills the container). */
  canvasRect(width: number, height: number): (Rect & { aspect: number }) | null {
    if (!this.on || !this.composite) return null;
    const { width: w, height: h } = this.composite;
    return { ...fitPlate(width, height, w, h), aspect: w / h }; // the engine's camera: exactly the plate's aspect
  }

  /** The plate pixel (column, row from the top, centres at integers, true size) under a
   * client position over the canvas' client rect, in plate mode; else null. */
  pixelAt(clientX: number, clientY: number, canvas: Rect): { x: number; y: number } | null {
    if (!this.active || !this.composite) return null;
    return platePixel(clientX, clientY, canvas, this.composite.width, this.composite.height);
  }

  /** The horizon handle's row as a fraction of the canvas height, or null when it is hidden. */
  get horizonRow(): number | null {
    return this.horizon.row;
  }

  /** Shows the handle at the view's horizon in plate mode with the camera free; else hides it. */
  placeHorizon(): void {
    const { canvas, camera } = this.view;
    const rect = { left: canvas.offsetLeft, top: canvas.offsetTop, width: canvas.clientWidth, height: canvas.clientHeight };
    const show = this.on && !this.view.cameraLocked;
    this.horizon.place(rect, show ? horizonFraction(viewPitch(this.view.eye, this.view.target), camera.fov) : null);
  }

  /** Enters or leaves plate mode as the state now asks; `cameraChanged`: the matched camera did. */
  apply(cameraChanged: boolean): void {
    const was = this.on;
    const on = this.active;
    this.on = on;
    const view = this.view;
    view.prt?.setPlate(on ? view.background.plateTexture : null, on && this.composite!.shadowCatcher);
    if (on !== was || (on && cameraChanged)) view.resize();
    if (on && (cameraChanged || !was) && !this.horizon.active) {
      const cam = this.composite!.camera;
      view.setView(cam.eye, cam.target, cam.fov_y);
    }
    if (on !== was) this.onChange(on);
    this.placeHorizon();
    view.requestRender();
  }

  /** Moves the camera to the pitch that puts the horizon at `fraction`; the settings with it. */
  private dragHorizon(fraction: number): CompositeSettings | null {
    if (!this.active || this.view.cameraLocked || !this.composite) return null;
    const tilt = pitchForHorizon(fraction, this.view.camera.fov);
    const settings = withTilt(this.composite.settings, tilt);
    try {
      const cam = plateCamera(settings, this.composite.camera);
      this.view.setView(cam.eye, cam.target, cam.fov_y);
    } catch {
      return null; // a camera looking straight down: keep the view
    }
    return settings;
  }
}
