// Applies the engine's messages to the store and the view: scene frames build the PRT scene,
// lighting frames light it (and the backdrop), state drives the panels. Also the camera sync
// (state.camera in, debounced camera.set out) and the timings the tests read.

import type { App } from "./app";
import type { CompositeSettings, FixedFrame, LightingFrame, SceneFrame, ServerMessage, Vec3, ViewSettings } from "./protocol.gen";
import type { DecodedArrays } from "./net/frames";
import { buildPrtScene } from "./prt";
import type { Outgoing } from "./net/connection";
import { confirmDialog } from "./ui/confirm";
import { viewPitch, withTilt } from "./view/plateCamera";
import { backdropSamples, chooseView, luminances } from "./view/autoView";

/** The server's "confirm" reply (protocol: Confirm), as far as the page uses it. */
interface ConfirmLike {
  seq: number;
  message: string;
  estimate?: { verdict?: string };
}

export class Session {
  ready = false;
  private strokeSeq = -1;
  private strokeReleasedAt = 0;
  private lastProject = "";
  /** The view the project opened with (the Home key goes back to it). */
  openedCamera: { eye: Vec3; target: Vec3; fov: number } | null = null;
  private sentCamera = "";
  private moved = false;
  private cameraTimer: ReturnType<typeof setTimeout> | null = null;
  /** The view settings: the server's last seen, the last sent (JSON), a send pending. */
  private serverView = "";
  private sentView = "";
  private viewTimer: ReturnType<typeof setTimeout> | null = null;
  /** Set while the page itself applies view settings (the server's, or the first view's). */
  private applyingView = false;
  /** The project has no saved view: choose one once its first lit frame is drawn. */
  private firstViewPending = false;

  constructor(private readonly app: App) {
    const { store, view } = app;
    store.on("exposure", (stops) => {
      view.prt?.setExposure(stops);
      view.background.setExposure(stops);
      view.requestRender();
      this.viewChanged();
    });
    store.on("backdrop", (mode) => { view.plate.setBackdrop(mode); this.viewChanged(); });
    // store.setCameraLocked or view.setCameraLocked: either keeps the other in step
    store.on("cameraLocked", (locked) => view.setCameraLocked(locked));
    view.onCameraLocked = (locked) => { if (store.cameraLocked !== locked) store.setCameraLocked(locked); };
    // Plate mode shows the composite's matched camera; leaving it goes back to the project's.
    view.plate.onChange = (on) => {
      const cam = store.state?.camera;
      if (!on && cam) this.applyCamera(cam.eye, cam.target, cam.fov_y, false);
    };
    view.plate.onHorizonCommit = (composite) => { app.conn.send({ type: "composite.set", composite }); };
    store.on("connection", ({ status }) => { if (status === "open") this.lastProject = ""; });
    const showSelected = () => {
      const s = store.stroke(store.selected);
      if (s && !s.hidden) view.selectionOverlay.show(s.points, s.radius, "#7fb6ff");
      else view.selectionOverlay.clear();
      view.requestRender();
    };
    store.on("selection", showSelected);
    store.on("state", showSelected);
    view.controls.addEventListener("change", () => { this.moved = true; });
    view.controls.addEventListener("end", () => { if (this.moved) this.cameraSettled(); this.moved = false; });
  }

  /** Remembers the stroke.add seq so its answering frame can be timed. */
  strokeReleased(seq: number): void {
    this.strokeSeq = seq;
    this.strokeReleasedAt = performance.now();
  }

  handle(msg: ServerMessage, arrays: DecodedArrays | null): void {
    const { store, messages } = this.app;
    switch (msg.type) {
      case "scene": return this.onScene(msg, arrays ?? {});
      case "lighting": return this.onLighting(msg, arrays ?? {});
      case "fixed": return this.onFixed(msg, arrays ?? {});
      case "state": {
        store.state = msg;
        const project = `${msg.project.folder}/${msg.project.name}`;
        if (project !== this.lastProject) {
          this.lastProject = project;
          this.openedCamera = { eye: msg.camera.eye, target: msg.camera.target, fov: msg.camera.fov_y };
          this.applyCamera(msg.camera.eye, msg.camera.target, msg.camera.fov_y, false);
          this.app.view.plate.setComposite(msg.composite ?? null, true);
          this.applyServerView(msg.view ?? null, true);
        } else {
          this.app.view.plate.setComposite(msg.composite ?? null);
          this.applyServerView(msg.view ?? null, false);
        }
        store.emit("state", msg);
        return;
      }
      case "ack": {
        // camera.set, project.save and composite.set change the revision but keep the lights
        // (no lighting frame; the server's LIGHTS_KEPT)
        const kind = this.app.conn.typeOf(msg.seq);
        if ((kind === "camera.set" || kind === "project.save" || kind === "composite.set" || kind === "view.set") && store.lightsRevision === (store.state?.revision ?? -1)) {
          store.lightsRevision = msg.revision;
        }
        return;
      }
      case "progress": return store.emit("progress", msg);
      case "error": return messages.error(msg.message);
      default:
        if ((msg as { type: string }).type === "confirm") void this.onConfirm(msg as unknown as ConfirmLike);
        return;
    }
  }

  /** A long or large precompute: ask, then send the same request again with confirm: true. */
  private async onConfirm(msg: ConfirmLike): Promise<void> {
    const { conn, messages } = this.app;
    const original = conn.confirmableMessage(msg.seq);
    if (!original) return; // another client's request
    if (msg.estimate?.verdict === "refuse") return messages.error(msg.message);
    if (await confirmDialog("Long precompute", msg.message)) {
      conn.request({ ...original, confirm: true } as unknown as Outgoing).reply.catch(this.app.fail);
    }
  }

  private onScene(frame: SceneFrame, arrays: DecodedArrays): void {
    const { store, view, messages } = this.app;
    performance.mark("envpaint:scene-frame");
    let prt;
    try {
      prt = buildPrtScene(frame.gpu, arrays);
    } catch (err) {
      messages.error(`The viewport could not build the scene: ${(err as Error).message}`);
      return;
    }
    performance.mark("envpaint:prt-built");
    store.scene = { frame, arrays };
    view.setPrt(prt);
    performance.mark("envpaint:bvh-built");
    prt.setExposure(store.exposure);
    const lit = store.lighting;
    if (lit) {
      try {
        prt.setLighting(lit.coeffs, lit.frame.rotation);
        if (lit.frame.fine !== undefined) prt.setFine(lit.frame.fine, lit.arrays);
      } catch { /* a new basis or mesh: wait for its lighting frame */ }
    }
    // a scene frame drops the fixed layer: the server sends the new scene's after it
    store.emit("scene", { frame, arrays });
  }

  private onLighting(frame: LightingFrame, arrays: DecodedArrays): void {
    const { store, view, messages } = this.app;
    if (!this.ready) performance.mark("envpaint:first-lighting-frame");
    const coeffs = arrays.coeffs?.data;
    if (!(coeffs instanceof Float32Array)) {
      messages.error("The engine sent a lighting frame without float32 coeffs.");
      return;
    }
    // a partial frame (coeffs as soon as solved, before the autosave) has no env: keep the last
    const partial = (frame as { partial?: boolean }).partial === true;
    const env = arrays.env ?? store.lighting?.env ?? null;
    store.lighting = { frame, coeffs, env, arrays };
    if (!partial) store.lightingFrames++; // counts frames that brought both coeffs and env
    if (!partial) store.lightsRevision = frame.revision; // the full frame (env too) follows a partial one
    if (arrays.env && env && env.shape.length === 3 && env.data instanceof Float32Array) view.background.setEnv(env.data, env.shape[0], env.shape[1]);
    if (view.prt) {
      try {
        view.prt.setLighting(coeffs, frame.rotation);
        // a refined design's fine lobes (null: none); a partial frame keeps the last
        if (frame.fine !== undefined) view.prt.setFine(frame.fine, arrays);
      } catch (err) {
        messages.error(`The viewport could not apply the lighting: ${(err as Error).message}`);
      }
      const answersStroke = frame.seq === this.strokeSeq && this.strokeSeq >= 0;
      view.onNextRender(() => {
        if (this.firstViewPending && !partial) this.chooseFirstView();
        if (!this.ready) {
          performance.mark("envpaint:first-shaded-frame");
          this.ready = true;
          this.app.timings.firstShadedFrameMs = performance.now();
        }
        if (answersStroke) {
          this.app.timings.lastStrokeToViewMs = performance.now() - this.strokeReleasedAt;
          this.strokeSeq = -1;
        }
      });
    }
    view.requestRender();
    store.emit("lighting", { frame, arrays });
  }

  /** The base HDRI's fixed layer for the scene shown (prt/fixed.ts): shown while the lights
   * are at its rotation, so hidden during a rotate drag until the release's layer comes. */
  private onFixed(frame: FixedFrame, arrays: DecodedArrays): void {
    const { view, messages } = this.app;
    if (!view.prt) return;
    try {
      view.prt.setFixed(frame.fixed, frame.rotation, arrays);
    } catch (err) {
      messages.error(`The viewport could not apply the base HDRI: ${(err as Error).message}`);
    }
    view.requestRender();
  }

  /** The project's saved view settings: applied when it opens, or when another page changed
   * them (not our own, echoed); none saved: the first lit frame chooses them. */
  private applyServerView(saved: ViewSettings | null, opened: boolean): void {
    const key = JSON.stringify(saved);
    if (!opened && key === this.serverView) return;
    this.serverView = key;
    if (!opened && key === this.sentView) return; // our own change, echoed
    this.firstViewPending = opened && saved === null;
    const { store, view } = this.app;
    if (this.firstViewPending && view.prt && store.lightsRevision >= (store.state?.revision ?? 0)) {
      // this project's lights came before its state: choose at the next frame
      view.onNextRender(() => { if (this.firstViewPending) this.chooseFirstView(); });
      view.requestRender();
    }
    if (saved === null) return;
    this.applyView(saved.exposure, saved.backdrop);
  }

  private applyView(exposure: number | undefined, backdrop: ViewSettings["backdrop"] | undefined): void {
    const { store } = this.app;
    this.applyingView = true;
    try {
      if (exposure !== undefined && exposure !== store.exposure) store.setExposure(exposure);
      if (backdrop !== undefined && backdrop !== store.backdrop) store.setBackdrop(backdrop);
    } finally {
      this.applyingView = false;
    }
  }

  /** A project without a saved view opens at a chosen one (view/autoView.ts); not saved. */
  private chooseFirstView(): void {
    const { view, store } = this.app;
    if (store.lightsRevision < (store.state?.revision ?? -1)) return; // not this project's lights yet
    this.firstViewPending = false;
    const env = store.lighting?.env;
    if (!view.prt || !env || env.shape.length !== 3 || !(env.data instanceof Float32Array)) return;
    const meshes = view.prt.meshes.filter((m) => m.visible);
    const objects = view.prt.meshes.filter((m) => !m.userData.prt.ground).map((m) => ({
      offset: m.userData.prt.vertexOffset as number, count: m.geometry.getAttribute("position").count }));
    const radiance = view.readbackRadiance(false);
    const backdrop = backdropSamples(view.camera, meshes, env.data, env.shape[0], env.shape[1]);
    const choice = chooseView(luminances(radiance, objects), backdrop, !!store.state?.composite);
    this.applyView(choice.exposure, choice.backdrop === "photo" ? undefined : choice.backdrop);
    this.app.timings.firstViewChosenMs = performance.now();
    view.requestRender();
  }

  /** The user changed the exposure or the backdrop: the project remembers it (debounced). */
  private viewChanged(): void {
    if (this.applyingView) return;
    this.firstViewPending = false; // the user's choice wins over the first view's
    if (this.viewTimer) clearTimeout(this.viewTimer);
    this.viewTimer = setTimeout(() => {
      this.viewTimer = null;
      const { store, conn } = this.app;
      const settings: ViewSettings = { exposure: store.exposure, backdrop: store.backdrop };
      const key = JSON.stringify(settings);
      if (key === this.serverView) return;
      if (conn.send({ type: "view.set", view: settings }) >= 0) this.sentView = key;
    }, 400);
  }

  /** Moves the view; with `send`, the project remembers it (debounced like a user's orbit), and
   * then it is a user's move, which a locked camera refuses. */
  applyCamera(eye: Vec3, target: Vec3, fov: number, send: boolean): void {
    if (send && this.app.store.cameraLocked) return; // a user's move (Home, the setCamera hook): locked
    this.app.view.setView(eye, target, fov);
    if (send) this.cameraSettled();
    else this.sentCamera = this.cameraKey();
  }

  /** The view, rounded so that float noise from the controls is no change. */
  private cameraKey(): string {
    const { view } = this.app;
    return JSON.stringify([...view.eye, ...view.target, view.camera.fov].map((v) => Number(v.toFixed(6))));
  }

  private cameraSettled(): void {
    if (this.cameraTimer) clearTimeout(this.cameraTimer);
    this.cameraTimer = setTimeout(() => {
      const { view, conn } = this.app;
      const eye = view.eye, target = view.target, fov = view.camera.fov;
      const composite = view.plate.compositeState;
      if (view.plate.active && composite) return this.plateCameraSettled(composite.settings, eye, target);
      const key = this.cameraKey();
      if (key === this.sentCamera || view.camera.position.distanceTo(view.controls.target) === 0) return;
      if (conn.send({ type: "camera.set", eye, target, fov_y: fov }) >= 0) this.sentCamera = key;
    }, 400);
  }

  /** In plate mode the view is the matched camera: a move changes the composite's eye and
   * target (and its tilt, if it gives one), not the project's camera. */
  private plateCameraSettled(settings: CompositeSettings, eye: Vec3, target: Vec3): void {
    if (eye.every((v, k) => v === target[k])) return;
    let next: CompositeSettings = { ...settings, eye, target };
    if (settings.tilt !== undefined || settings.horizon !== undefined) next = withTilt(next, viewPitch(eye, target));
    this.app.conn.send({ type: "composite.set", composite: next });
  }
}
