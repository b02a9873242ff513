// The viewport's backdrop: the environment map (Mitsuba lat-long layout, looked up per pixel
// along the view ray exactly as docs/conventions.md states it), a neutral grey, or in plate
// mode (backdrop "photo" with a plate loaded) the plate, filling the canvas exactly (the
// canvas has its aspect). Everything times the exposure, as the exported composite.

import * as THREE from "three";

export type BackdropMode = "env" | "grey" | "photo";

/** Linear grey of the neutral backdrop. */
export const GREY = 0.05;

const vertexShader = /* glsl */ `
uniform mat4 uProjInv;
uniform mat4 uCamWorld;
out vec3 vDir;
void main() {
  vec4 view = uProjInv * vec4(position.xy, 1.0, 1.0);
  vDir = (uCamWorld * vec4(view.xyz / view.w, 0.0)).xyz;
  gl_Position = vec4(position.xy, 0.0, 1.0);
}`;

// Mitsuba layout: column i at u = (i + 0.5) / W, row j at t = j / (H - 1) (row 0 is +Y),
// d(u, t) = (sin 2πu sin θ, cos θ, -cos 2πu sin θ), θ = π t. Inverse: u = atan2(d.x, -d.z) / 2π,
// t = acos(d.y) / π. Bilinear, wrapping in u at x = uW - 0.5, clamping rows at y = t (H - 1).
const fragmentShader = /* glsl */ `
precision highp float;
precision highp sampler2D;
uniform int uMode;            // 0 env, 1 grey, 3 plate
uniform sampler2D uEnv;
uniform ivec2 uEnvSize;       // (W, H)
uniform float uExposure;      // 2^stops
uniform vec3 uGrey;
uniform sampler2D uPlate;     // row 0 at the top (flipY false), sRGB decoded to linear
uniform vec4 uViewport;       // device pixels: x, y, width, height
in vec3 vDir;
layout(location = 0) out highp vec4 pc_fragColor;
#define gl_FragColor pc_fragColor
const float PI = 3.14159265358979;
vec3 texel(int i, int j) { return texelFetch(uEnv, ivec2(i, j), 0).rgb; }
vec3 envLookup(vec3 d) {
  int W = uEnvSize.x; int H = uEnvSize.y;
  float u = fract(atan(d.x, -d.z) / (2.0 * PI));
  float t = acos(clamp(d.y, -1.0, 1.0)) / PI;
  float x = u * float(W) - 0.5;
  float y = t * float(H - 1);
  float x0f = floor(x); float y0f = floor(y);
  float fx = x - x0f; float fy = y - y0f;
  int x0 = int(x0f); x0 = x0 < 0 ? x0 + W : x0;
  int x1 = x0 + 1 == W ? 0 : x0 + 1;
  int y0 = clamp(int(y0f), 0, H - 1);
  int y1 = min(y0 + 1, H - 1);
  vec3 top = mix(texel(x0, y0), texel(x1, y0), fx);
  vec3 bottom = mix(texel(x0, y1), texel(x1, y1), fx);
  return mix(top, bottom, fy);
}
void main() {
  vec3 c;
  if (uMode == 0 && uEnvSize.x > 0) c = envLookup(normalize(vDir)) * uExposure;
  else if (uMode == 3) {
    // the very lookup the ground's shadow catcher makes (prt/mesh.frag.glsl), so the two agree
    vec2 uv = (gl_FragCoord.xy - uViewport.xy) / uViewport.zw;
    c = texture(uPlate, vec2(uv.x, 1.0 - uv.y)).rgb * uExposure;
  }
  else c = uGrey;
  gl_FragColor = vec4(c, 1.0);
  #include <colorspace_fragment>
}`;

/** The plate's texture as the backdrop and the ground's shadow catcher sample it: sRGB,
 * row 0 at the top (flipY false: an ImageBitmap ignores flipY anyway), mipmapped. */
export function plateTexture(image: HTMLImageElement | ImageBitmap | HTMLCanvasElement): THREE.Texture {
  const tex = new THREE.Texture(image);
  tex.colorSpace = THREE.SRGBColorSpace;
  tex.flipY = false;
  tex.minFilter = THREE.LinearMipmapLinearFilter;
  tex.magFilter = THREE.LinearFilter;
  tex.generateMipmaps = true;
  tex.needsUpdate = true;
  return tex;
}

export class Background {
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.OrthographicCamera(-1, 1, 1, -1, 0, 1);
  mode: BackdropMode = "env";
  private readonly material: THREE.ShaderMaterial;
  private envTexture: THREE.DataTexture | null = null;
  private plate: THREE.Texture | null = null;
  private readonly viewport = new THREE.Vector4();

  constructor() {
    const geometry = new THREE.BufferGeometry();
    // one triangle that covers the screen
    geometry.setAttribute("position", new THREE.Float32BufferAttribute([-1, -1, 0, 3, -1, 0, -1, 3, 0], 3));
    this.material = new THREE.ShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader,
      fragmentShader,
      depthTest: false,
      depthWrite: false,
      uniforms: {
        uMode: { value: 0 },
        uEnv: { value: null },
        uEnvSize: { value: new THREE.Vector2(0, 0) },
        uExposure: { value: 1 },
        uGrey: { value: new THREE.Vector3(GREY, GREY, GREY) },
        uPlate: { value: null },
        uViewport: { value: this.viewport },
        uProjInv: { value: new THREE.Matrix4() },
        uCamWorld: { value: new THREE.Matrix4() },
      },
    });
    const mesh = new THREE.Mesh(geometry, this.material);
    mesh.frustumCulled = false;
    this.scene.add(mesh);
  }

  /** env: (h, w, 3) float32 linear, Mitsuba layout, row 0 at the top (+Y). */
  setEnv(env: Float32Array, height: number, width: number): void {
    const rgba = new Float32Array(width * height * 4);
    for (let p = 0; p < width * height; p++) {
      rgba[4 * p] = env[3 * p];
      rgba[4 * p + 1] = env[3 * p + 1];
      rgba[4 * p + 2] = env[3 * p + 2];
      rgba[4 * p + 3] = 1;
    }
    const old = this.envTexture;
    if (old && old.image.width === width && old.image.height === height) {
      (old.image.data as Float32Array).set(rgba);
      old.needsUpdate = true;
    } else {
      old?.dispose();
      // Row j of the array is texel row j (no flip); texelFetch reads it unfiltered.
      const tex = new THREE.DataTexture(rgba, width, height, THREE.RGBAFormat, THREE.FloatType);
      tex.minFilter = THREE.NearestFilter;
      tex.magFilter = THREE.NearestFilter;
      tex.generateMipmaps = false;
      tex.flipY = false;
      tex.colorSpace = THREE.NoColorSpace;
      tex.needsUpdate = true;
      this.envTexture = tex;
      this.material.uniforms.uEnv.value = tex;
    }
    this.material.uniforms.uEnvSize.value.set(width, height);
  }

  /** The plate's display image (GET /api/plate), or null. */
  setPlate(image: HTMLImageElement | ImageBitmap | HTMLCanvasElement | null): void {
    this.plate?.dispose();
    this.plate = null;
    if (image) this.plate = plateTexture(image);
    this.material.uniforms.uPlate.value = this.plate;
  }

  /** The plate's texture (the ground samples it too), or null. */
  get plateTexture(): THREE.Texture | null {
    return this.plate;
  }

  setMode(mode: BackdropMode): void {
    this.mode = mode;
  }

  setExposure(stops: number): void {
    this.material.uniforms.uExposure.value = Math.pow(2, stops);
  }

  /** Draws the backdrop for `camera` into the current target (call before the scene); with
   * `plate`, the plate fills it. */
  render(renderer: THREE.WebGLRenderer, camera: THREE.PerspectiveCamera, plate = false): void {
    const u = this.material.uniforms;
    // "photo" without a plate to show (none loaded yet): the neutral grey
    u.uMode.value = plate && this.plate ? 3 : this.mode === "env" ? 0 : 1;
    renderer.getCurrentViewport(this.viewport);
    u.uProjInv.value.copy(camera.projectionMatrixInverse);
    u.uCamWorld.value.copy(camera.matrixWorld);
    renderer.render(this.scene, this.camera);
  }

  dispose(): void {
    this.envTexture?.dispose();
    this.plate?.dispose();
    this.material.dispose();
  }
}
