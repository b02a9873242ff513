// A standalone page for tests/e2e/test_prt_consistency.py: loads a 'scene' binary frame,
// sets lights, reads back per-vertex radiance and times frames. Drive it via window.prt.

import * as THREE from "three";
import { decodeFrame } from "../src/net/frames";
import { buildPrtScene, type PrtScene } from "../src/prt";
import type { PrtFixed } from "../src/prt/fixed";
import type { PrtFine } from "../src/prt/scene";
import { plateTexture } from "../src/view/background";

type Vec3 = [number, number, number];

const canvas = document.getElementById("view") as HTMLCanvasElement;
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
renderer.outputColorSpace = THREE.SRGBColorSpace;
renderer.toneMapping = THREE.NoToneMapping;
renderer.setPixelRatio(1);
renderer.setSize(canvas.width, canvas.height, false);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(35, canvas.width / canvas.height, 0.01, 100);
let prt: PrtScene | null = null;

function place(eye: Vec3, target: Vec3, fovY?: number): void {
  camera.position.set(...eye);
  camera.lookAt(new THREE.Vector3(...target));
  if (fovY) camera.fov = fovY;
  camera.updateProjectionMatrix();
  camera.updateMatrixWorld();
}

function base64(bytes: Uint8Array): string {
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

function finish(): void {
  const gl = renderer.getContext();
  gl.finish();
  const pixel = new Uint8Array(4);
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel); // a finish SwiftShader cannot skip
}

const api = {
  async load(url: string): Promise<Record<string, unknown>> {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
    const frame = decodeFrame<{ gpu: unknown }>(await response.arrayBuffer());
    prt?.dispose();
    if (prt) scene.remove(prt.group);
    const t0 = performance.now();
    prt = buildPrtScene(frame.header.gpu, frame.arrays);
    scene.add(prt.group);
    return { buildMs: performance.now() - t0, meshes: prt.meshes.length, renderer: renderer.getContext().getParameter(renderer.getContext().VERSION) };
  },
  /** Lights, and the rotation they are at (the fixed layer shows at its own). */
  setLighting(coeffs: number[], rotation?: Vec3): void {
    prt!.setLighting(new Float32Array(coeffs), rotation);
  },
  /** A 'fixed' frame (envpaint/viewport/fixed.py) from `url`; returns whether it shows. */
  async loadFixed(url: string): Promise<boolean> {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
    const frame = decodeFrame<{ fixed: PrtFixed | null; rotation: Vec3 }>(await response.arrayBuffer());
    prt!.setFixed(frame.header.fixed, frame.header.rotation, frame.arrays);
    return prt!.fixedVisible;
  },
  /** A lighting frame's fine lobes (envpaint/viewport/fine.py) from `url`; returns their count. */
  async loadFine(url: string): Promise<number> {
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${url}: HTTP ${response.status}`);
    const frame = decodeFrame<{ fine: PrtFine | null }>(await response.arrayBuffer());
    prt!.setFine(frame.header.fine, frame.arrays);
    return frame.header.fine?.count ?? 0;
  },
  setExposure(stops: number): void {
    prt!.setExposure(stops);
  },
  /** Plate mode on the ground: a plate of one sRGB 8-bit colour (null: off), with or without
   * the shadow catcher. Returns the ground's radiance without the object (or null). */
  setPlate(srgb8: Vec3 | null, shadowCatcher: boolean): number[] | null {
    let tex: THREE.Texture | null = null;
    if (srgb8) {
      const plate = document.createElement("canvas");
      plate.width = 64;
      plate.height = 48;
      const ctx = plate.getContext("2d")!;
      ctx.fillStyle = `rgb(${srgb8.join(",")})`;
      ctx.fillRect(0, 0, plate.width, plate.height);
      tex = plateTexture(plate);
    }
    prt!.setPlate(tex, shadowCatcher);
    return prt!.groundWithout();
  },
  /** Per-vertex linear radiance (N * 3 float32, base64) seen from `eye`. */
  readback(eye: Vec3, target: Vec3, fovY = 35): string {
    place(eye, target, fovY);
    const out = prt!.readbackRadiance(renderer, camera);
    return base64(new Uint8Array(out.buffer, out.byteOffset, out.byteLength));
  },
  /** Renders the display path; returns the canvas' RGBA8 pixels (base64, bottom row first). */
  render(eye: Vec3, target: Vec3, fovY = 35): string {
    place(eye, target, fovY);
    renderer.setClearColor(0x000000, 1);
    renderer.render(scene, camera);
    const gl = renderer.getContext();
    const pixels = new Uint8Array(canvas.width * canvas.height * 4);
    gl.readPixels(0, 0, canvas.width, canvas.height, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
    return base64(pixels);
  },
  /** Median ms of `frames` frames, the eye moving a little each frame (so the glossy pass reruns). */
  time(eye: Vec3, target: Vec3, frames: number): { median: number; all: number[] } {
    const all: number[] = [];
    for (let i = 0; i <= frames; i++) {
      place([eye[0] + 1e-3 * i, eye[1], eye[2]], target);
      const t0 = performance.now();
      renderer.render(scene, camera);
      finish();
      if (i > 0) all.push(performance.now() - t0); // frame 0 compiles the shaders
    }
    const sorted = [...all].sort((a, b) => a - b);
    return { median: sorted[Math.floor(sorted.length / 2)], all };
  },
};

(window as unknown as { prt: typeof api }).prt = api;
document.title = "envpaint PRT harness (ready)";
