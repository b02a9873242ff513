// The viewport's PRT shading: every vertex's radiance computed on the GPU exactly as the
// engine's SceneTransfer.radiance (docs/viewport.md), view-dependent glossy term included.
//
// A pass draws each scene vertex as a point into its own texel of an RGBA32F target, with
// radiance.glsl; the meshes read their vertices' texels and apply exposure and sRGB. The
// pass reruns for glossy objects when the eye moves and for all when the lights change; it
// runs from the meshes' onBeforeRender (a nested render, as three's Reflector does), so a
// frame costs no CPU work beyond uniforms. readbackRadiance runs it and reads the target.

import * as THREE from "three";
import { type ArrayInput, type PrtMeta, arrayView, dataTexture, floatVolume } from "./data";
import type { LightingFrame } from "../protocol.gen";

/** A lighting frame's fine lobes (envpaint/viewport/fine.py fine_payload). */
export type PrtFine = NonNullable<LightingFrame["fine"]>;
import { groundWithout, LIGHT_ROWS, LightTable, lobeTable } from "./lights";
import { buildDiffusePass, buildObject, type ObjectContext, type PrtObject, type SceneArrays } from "./objects";
import { combinedShadowed, FixedLayer, PEAK_ROW, type PrtFixed, sameRotation } from "./fixed";
import { groundFade, type Box2 } from "../view/groundFade";

/** Texels a row of the position and face textures (radiance.glsl's vertexPosition). */
const ROW = 4096;

/** Items of `size` values (3) as RGBA texels, ROW a row, the fourth channel zero. */
function rows4(src: Float32Array | Uint32Array, size: number, format: THREE.PixelFormat,
  type: THREE.TextureDataType, internal?: THREE.PixelFormatGPU): THREE.DataTexture {
  const items = src.length / size;
  const height = Math.max(1, Math.ceil(items / ROW));
  const out = src instanceof Float32Array ? new Float32Array(ROW * height * 4) : new Uint32Array(ROW * height * 4);
  for (let i = 0; i < items; i++) for (let c = 0; c < size; c++) out[4 * i + c] = src[size * i + c];
  return dataTexture(out, ROW, height, format, type, internal);
}

export class PrtScene {
  readonly group = new THREE.Group();
  readonly meshes: THREE.Mesh[];
  private readonly meta: PrtMeta;
  private readonly objects: PrtObject[] = [];
  private readonly target: THREE.WebGLRenderTarget;
  private readonly lights: LightTable;
  private readonly shared: THREE.Texture[];
  private readonly passScene = new THREE.Scene();
  /** The glossy bounce's diffuse pass, its target and the lighting version it holds. */
  private readonly diffusePass: { scene: THREE.Scene; points: THREE.Points; target: THREE.WebGLRenderTarget } | null = null;
  private diffuseVersion = -1;
  private readonly albedo: Float32Array;
  /** The shadow catcher's unoccluded transfer row (one value a light), or null. */
  private readonly unoccluded: Float32Array | null;
  private readonly groundIndex: number;
  /** Texture sizes to check against the GPU's limit before the first pass. */
  private readonly sizes: [string, number, number][];
  private checked = false;
  private lightingVersion = 0;
  private stops = 0;
  private without: [number, number, number] | null = null;
  private lobeWithout: [number, number, number] | null = null;
  private readonly eye = new THREE.Vector3();
  /** The base HDRI's fixed layer, its textures, and the displayed lights' rotation. */
  private readonly fixed: FixedLayer;
  private readonly fixedTextures: THREE.Texture[] = [];
  private lightRotation: number[] | null = null;
  private fixedShown = false;
  /** A refined design's fine lobes: the per-vertex diffuse buffer, the textures shown. */
  private readonly fineDiffuse: Float32Array;
  private readonly fineTextures: THREE.Texture[] = [];
  /** The ground's own shadow flags (the scene frame's), before the fixed layer's. */
  private baseShadowed: Uint8Array | null = null;

  /** Builds the scene from a scene frame's `gpu` metadata and its arrays (docs/protocol.md). */
  constructor(metaIn: unknown, arrays: Record<string, ArrayInput>) {
    const meta = metaIn as PrtMeta;
    if (!meta || meta.version !== 3) throw new Error(`PRT: unsupported scene data version ${String(meta?.version)}`);
    this.meta = meta;
    const get = <T extends ArrayBufferView>(name: string): T => {
      if (!(name in arrays)) throw new Error(`PRT: the scene frame has no array '${name}'`);
      return arrayView(arrays[name]) as T;
    };
    const n = meta.lights;
    const width = meta.diffuseWidth;
    const height = Math.max(1, Math.ceil(meta.vertices / width));
    const radianceTarget = () => new THREE.WebGLRenderTarget(width, height, {
      type: THREE.FloatType, format: THREE.RGBAFormat, depthBuffer: false, stencilBuffer: false,
      minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false,
    });
    this.target = radianceTarget();
    const d = meta.diffuse;
    const diffuse = dataTexture(get<Uint16Array>("diffuse"), d.width, d.height, THREE.RGBAFormat, THREE.HalfFloatType);
    const centres = get<Float32Array>("centres");
    this.lights = new LightTable(n, d.texels, centres);
    const dirs = get<Float32Array>("directions").subarray(0, 3 * meta.directions);
    const dirData = new Float32Array(meta.directions * 4);
    for (let k = 0; k < meta.directions; k++) dirData.set(dirs.subarray(3 * k, 3 * k + 3), 4 * k);
    const directions = dataTexture(dirData, meta.directions, 1, THREE.RGBAFormat, THREE.FloatType);
    const blockedData = get<Uint32Array>("blocked");
    const blockedRows = blockedData.length / meta.blockedWidth;
    const blocked = dataTexture(blockedData, meta.blockedWidth, blockedRows, THREE.RedIntegerFormat, THREE.UnsignedIntType, "R32UI");
    const groups = Math.ceil(n / 4);
    const lobes = dataTexture(lobeTable(centres, dirs, n, meta.sharpness), groups, meta.directions, THREE.RGBAFormat, THREE.FloatType);
    this.shared = [diffuse, this.lights.texture, directions, blocked, lobes];
    this.sizes = [
      ["diffuse transfer", d.width, d.height], ["blocked directions", meta.blockedWidth, blockedRows],
      ["lobes", groups, meta.directions], ["radiance", width, height], ["lights", this.lights.width, LIGHT_ROWS],
    ];

    const data: SceneArrays = {
      positions: get("positions"), normals: get("normals"), indices: get("indices"), albedo: get("albedo"),
      lobeColours: get("lobeColours"), levelWeights: get("levelWeights"), blockRange: get("blockRange"),
    };
    this.albedo = data.albedo;
    // the shadow catcher's data (meta.ground: the one flat Lambertian ground, else null)
    this.groundIndex = meta.ground && "shadowed" in arrays && "groundUnoccluded" in arrays ? meta.ground.object : -1;
    const shadowed = this.groundIndex >= 0 ? get<Uint8Array>("shadowed") : null;
    this.unoccluded = this.groundIndex >= 0 ? get<Float32Array>("groundUnoccluded") : null;
    if (this.unoccluded && this.unoccluded.length !== n) throw new Error(`PRT: groundUnoccluded has ${this.unoccluded.length} values for ${n} lights`);

    this.group.name = "prt";
    const bounce = meta.bounce && meta.objects.some((o) => o.glossy)
      ? { positions: rows4(data.positions, 3, THREE.RGBAFormat, THREE.FloatType),
          faces: rows4(data.indices, 3, THREE.RGBAIntegerFormat, THREE.UnsignedIntType, "RGBA32UI"),
          diffuse: radianceTarget() }
      : null;
    if (bounce) {
      this.shared.push(bounce.positions, bounce.faces);
      this.sizes.push(["positions", ROW, bounce.positions.image.height], ["faces", ROW, bounce.faces.image.height]);
    }
    this.fixed = new FixedLayer(meta.vertices);
    this.fineDiffuse = new Float32Array(meta.vertices * 3);
    const ctx: ObjectContext = {
      meta, arrays: data, get, diffuse, lights: this.lights.texture, directions, blocked, lobes,
      target: this.target, bounce, viewport: new THREE.Vector4(), groundIndex: this.groundIndex, shadowed,
      fixed: this.fixed, fineDiffuse: this.fineDiffuse,
    };
    if (bounce) {
      const points = buildDiffusePass(ctx, bounce.diffuse);
      const scene = new THREE.Scene();
      scene.add(points);
      this.diffusePass = { scene, points, target: bounce.diffuse };
    }
    for (const [index, om] of meta.objects.entries()) {
      const o = buildObject(ctx, index, om);
      o.mesh.onBeforeRender = (renderer, _scene, camera) => {
        this.update(renderer, camera, false);
        if (om.ground) renderer.getCurrentViewport(ctx.viewport); // the plate's screen uv
      };
      this.passScene.add(o.points);
      this.group.add(o.mesh);
      this.objects.push(o);
    }
    this.meshes = this.objects.map((o) => o.mesh);
    const box = (m: THREE.Mesh): Box2 => {
      const b = m.geometry.boundingBox!;
      return { xz: [b.min.x, b.min.z, b.max.x, b.max.z] };
    };
    const others = this.objects.filter((o) => !o.meta.ground).map((o) => box(o.mesh));
    for (const o of this.objects.filter((g) => g.meta.ground)) {
      const fade = groundFade(box(o.mesh), others);
      this.uniforms(o).prtFade.value.set(fade.centre[0], fade.centre[1], fade.start, fade.end);
    }
  }

  /** New lights: coefficients flat (lights, 3), and the rotation they are at (the lighting
   * frame's; undefined: as before), which says whether the fixed layer is shown. */
  setLighting(coeffsIn: Float32Array | ArrayInput, rotation?: ArrayLike<number>): void {
    const coeffs = arrayView(coeffsIn as ArrayInput) as Float32Array;
    this.lights.set(coeffs);
    this.lightingVersion++;
    if (rotation !== undefined) this.lightRotation = Array.from(rotation);
    if (this.unoccluded && this.groundIndex >= 0) {
      const a = this.meta.objects[this.groundIndex].vertexOffset * 3;
      this.lobeWithout = groundWithout(this.unoccluded, coeffs, this.albedo.subarray(a, a + 3));
    }
    this.applyFixed();
  }

  /** A 'fixed' frame: the base HDRI's fixed layer shaded at `rotation` (null: no base). */
  setFixed(meta: PrtFixed | null, rotation: ArrayLike<number>, arrays: Record<string, ArrayInput>): void {
    const values = this.fixed.load(meta, Array.from(rotation), arrays);
    this.lights.setFixedLobes(this.fixed.lobes);
    if (this.diffusePass) this.diffusePass.points.geometry.getAttribute("prtFixedDiffuse").needsUpdate = true;
    for (const t of this.fixedTextures) t.dispose();
    this.fixedTextures.length = 0;
    const peaks = this.fixed.peaks;
    const peakTextures = peaks ? [
      dataTexture(peaks.table, peaks.count, 2, THREE.RGBAFormat, THREE.FloatType),
      dataTexture(peaks.blocked, PEAK_ROW, peaks.rows, THREE.RedIntegerFormat, THREE.UnsignedIntType, "R32UI"),
    ] : null;
    if (peakTextures) this.fixedTextures.push(...peakTextures);
    const power = this.fixed.directionPower;
    if (power && power.length !== 8 * this.meta.directions) throw new Error(`PRT: fixedDirectionPower has ${power.length / 8} directions for ${this.meta.directions}`);
    const powerTexture = power ? dataTexture(power, this.meta.directions, 2, THREE.RGBAFormat, THREE.FloatType) : null;
    if (powerTexture) this.fixedTextures.push(powerTexture);
    for (const [index, o] of this.objects.entries()) {
      const geometry = o.points.geometry;
      for (const name of ["prtFixedDiffuse", "prtFixedIrradiance"]) {
        const a = geometry.getAttribute(name);
        if (a) a.needsUpdate = true;
      }
      if (!o.meta.glossy) continue;
      const u = o.pass.uniforms;
      const v = values[index] ?? null;
      u.prtFixedMapY.value.set(...(v ? v.mapY : [-1, -1, -1, -1]));
      u.prtFixedFiltered.value.set(...(v ? v.filtered : [0, 0, 0, 0]));
      u.prtFixedFis.value.set(...(v ? v.fis : [0, 0, 0, 0]));
      const sampled = v && peakTextures && v.sampled.some((x) => x > 0);
      u.prtFixedPeakCount.value = sampled ? peaks!.count : 0;
      if (sampled) {
        u.prtFixedPeaks.value = peakTextures[0];
        u.prtFixedPeakBlocked.value = peakTextures[1];
        u.prtFixedPeakWords.value = peaks!.words;
      }
      if (!v) continue;
      // the level and the sampled flags: the peaks' BRDF, and the visible fraction's
      const levels = (o.meta.levels ?? []).length;
      if (v.level >= levels) throw new Error(`PRT: the fixed layer of '${o.meta.name}' uses level ${v.level} of ${levels}`);
      u.prtFixedSampled.value.set(...v.sampled);
      u.prtFixedLevel.value = v.level;
      const maps = dataTexture(v.maps, v.size[0], v.mapRows, THREE.RGBAFormat, THREE.HalfFloatType);
      const albedo = dataTexture(v.albedo, v.bins, 1, THREE.RGBAFormat, THREE.FloatType);
      this.fixedTextures.push(maps, albedo);
      u.prtFixedMaps.value = maps;
      u.prtFixedAlbedo.value = albedo;
      if (powerTexture) u.prtFixedPower.value = powerTexture;
      u.prtFixedMapSize.value.set(...v.size);
    }
    this.applyFixed(true);
  }

  /** A lighting frame's fine lobes (envpaint/viewport/fine.py; null: none): the axes, their
   * nearest precompute directions and coefficients as one texture, the fine diffuse per
   * vertex, per glossy object its fine table atlas (radiance.glsl PRT_FINE). */
  setFine(meta: PrtFine | null, arrays: Record<string, ArrayInput>): void {
    const get = (name: string): ArrayBufferView => {
      if (!(name in arrays)) throw new Error(`PRT: the lighting frame has no array '${name}'`);
      return arrayView(arrays[name]);
    };
    const count = meta ? meta.count : 0;
    let table: THREE.Texture | null = null;
    if (meta) {
      const axes = get("fineAxes") as Float32Array, coeffs = get("fineCoeffs") as Float32Array;
      const nearest = get("fineNearest") as Uint32Array, diffuse = get("fineDiffuse") as Float32Array;
      if (axes.length !== 3 * count || coeffs.length !== 3 * count || nearest.length !== count) throw new Error(`PRT: the fine arrays do not hold ${count} lobes`);
      if (diffuse.length !== this.fineDiffuse.length) throw new Error(`PRT: fineDiffuse has ${diffuse.length / 3} vertices for ${this.meta.vertices}`);
      const data = new Float32Array(Math.max(count, 1) * 8);
      for (let f = 0; f < count; f++) {
        data.set(axes.subarray(3 * f, 3 * f + 3), 4 * f);
        data[4 * f + 3] = nearest[f];
        data.set(coeffs.subarray(3 * f, 3 * f + 3), 4 * (count + f));
      }
      table = dataTexture(data, Math.max(count, 1), 2, THREE.RGBAFormat, THREE.FloatType);
      this.fineDiffuse.set(diffuse);
    } else {
      this.fineDiffuse.fill(0);
    }
    for (const t of this.fineTextures) t.dispose();
    this.fineTextures.length = 0;
    if (table) this.fineTextures.push(table);
    for (const [index, o] of this.objects.entries()) {
      const a = o.points.geometry.getAttribute("prtFineDiffuse");
      if (a) a.needsUpdate = true;
      if (!o.meta.glossy) continue;
      const u = o.pass.uniforms;
      const entry = meta?.objects[index] ?? null;
      u.prtFineCount.value = entry && table ? count : 0;
      if (!entry || !table) continue;
      const levels = (o.meta.levels ?? []).length;
      if (entry.levels.length !== levels) throw new Error(`PRT: the fine table of '${o.meta.name}' has ${entry.levels.length} levels for ${levels}`);
      const atlas = floatVolume(get(entry.glossyArray) as Float32Array, entry.glossyShape);
      this.fineTextures.push(atlas);
      u.prtFine.value = table;
      u.prtFineGlossy.value = atlas;
      u.prtFineHorizon.value = meta!.horizon;
      u.prtFineReachCos.value = entry.reachCos;
      u.prtFineBroad.value.set(...entry.broad.map((b) => (b ? 1 : 0)));
      u.prtFineLevelShape.value = entry.levels.map((l) => new THREE.Vector4(l.nO, l.nXi, l.nPhi, l.thetaMax));
      u.prtFineLevelZ.value = entry.levels.map((l) => l.z);
    }
    if (this.lightingVersion > 0) this.lightingVersion++;
  }

  /** Whether the fixed layer is shown: a layer, at the displayed lights' rotation. */
  get fixedVisible(): boolean {
    return this.fixed.meta !== null && sameRotation(this.fixed.rotation, this.lightRotation);
  }

  /** The passes' fixed weight and the ground's without and shadow flags, for fixedVisible. */
  private applyFixed(changed = false): void {
    const shown = this.fixedVisible;
    if (shown !== this.fixedShown || changed) {
      this.fixedShown = shown;
      for (const o of this.objects) o.pass.uniforms.prtFixedWeight.value = shown ? 1 : 0;
      if (this.diffusePass) (this.diffusePass.points.material as THREE.ShaderMaterial).uniforms.prtFixedWeight.value = shown ? 1 : 0;
      this.lightingVersion++;
      if (this.groundIndex >= 0) {
        const ground = this.objects[this.groundIndex];
        const attr = ground.mesh.geometry.getAttribute("prtShadowed") as THREE.BufferAttribute;
        const v0 = ground.meta.vertexOffset, v1 = v0 + ground.meta.vertexCount;
        const base = this.baseShadowed ??= (attr.array as Uint8Array).slice();
        const own = shown && this.fixed.shadowed ? this.fixed.shadowed.subarray(v0, v1) : null;
        (attr.array as Uint8Array).set(combinedShadowed(base, own));
        attr.needsUpdate = true;
      }
    }
    const lobes = this.lobeWithout;
    if (lobes && this.groundIndex >= 0) {
      const extra = (shown ? this.fixed.meta?.groundWithout : null) ?? [0, 0, 0];
      this.without = [0, 1, 2].map((c) => lobes[c] + extra[c]) as [number, number, number];
      this.uniforms(this.objects[this.groundIndex]).prtWithout.value.set(...this.without);
    }
  }

  setExposure(stops: number): void {
    this.stops = stops;
    for (const o of this.objects) this.uniforms(o).prtExposure.value = Math.pow(2, stops);
  }

  /** The exposure in stops the meshes show. */
  get exposure(): number {
    return this.stops;
  }

  /** Plate mode: ground meshes show `plate` (the backdrop's texture, row 0 at the top), darkened
   * by the object's shadow when `shadowCatcher`; null: they are shaded as any object. */
  setPlate(plate: THREE.Texture | null, shadowCatcher: boolean): void {
    for (const o of this.objects) {
      if (!o.meta.ground) continue;
      const u = this.uniforms(o);
      u.prtPlate.value = plate;
      u.prtPlateMode.value = plate === null ? 0 : shadowCatcher && o.mesh.userData.prt.catchesShadow ? 2 : 1;
    }
  }

  /** The ground's radiance without the object (albedo / pi * (groundUnoccluded . L)), or null
   * when the scene frame has no flat ground. */
  groundWithout(): [number, number, number] | null {
    return this.without ? [...this.without] : null;
  }

  /** Every vertex's linear radiance as seen from `camera`, flat (vertices, 3); with `force`
   * false the radiance pass reruns only for stale texels. */
  readbackRadiance(renderer: THREE.WebGLRenderer, camera: THREE.Camera, force = true): Float32Array {
    camera.updateMatrixWorld();
    this.update(renderer, camera, force);
    const { width, height } = this.target;
    const pixels = new Float32Array(width * height * 4);
    renderer.readRenderTargetPixels(this.target, 0, 0, width, height, pixels);
    const out = new Float32Array(this.meta.vertices * 3);
    for (let v = 0; v < this.meta.vertices; v++) {
      out[3 * v] = pixels[4 * v];
      out[3 * v + 1] = pixels[4 * v + 1];
      out[3 * v + 2] = pixels[4 * v + 2];
    }
    return out;
  }

  dispose(): void {
    for (const o of this.objects) {
      o.mesh.geometry.dispose();
      (o.mesh.material as THREE.Material).dispose();
      o.points.geometry.dispose();
      o.pass.dispose();
      for (const t of o.textures) t.dispose();
    }
    for (const t of this.shared) t.dispose();
    for (const t of this.fixedTextures) t.dispose();
    for (const t of this.fineTextures) t.dispose();
    this.target.dispose();
    if (this.diffusePass) {
      this.diffusePass.points.geometry.dispose();
      (this.diffusePass.points.material as THREE.Material).dispose();
      this.diffusePass.target.dispose();
    }
  }

  private uniforms(o: PrtObject): Record<string, THREE.IUniform> {
    return (o.mesh.material as THREE.ShaderMaterial).uniforms;
  }

  /** Reruns the radiance pass for the objects whose texels are stale (all, with `force`). */
  private update(renderer: THREE.WebGLRenderer, camera: THREE.Camera, force: boolean): void {
    if (this.lightingVersion === 0) return; // no lights yet: the target holds nothing to show
    const eye = this.eye.setFromMatrixPosition(camera.matrixWorld);
    let dirty = 0;
    for (const o of this.objects) {
      const stale = force || o.litVersion !== this.lightingVersion || (o.meta.glossy && !(o.eye && o.eye.equals(eye)));
      o.points.visible = stale;
      if (stale) dirty++;
    }
    if (dirty === 0) return;
    this.check(renderer);
    const previous = renderer.getRenderTarget();
    const autoClear = renderer.autoClear;
    const xr = renderer.xr.enabled;
    renderer.autoClear = false;
    renderer.xr.enabled = false;
    if (this.diffusePass && this.diffuseVersion !== this.lightingVersion) {
      // the glossy bounce reads every vertex's diffuse radiance for these lights
      renderer.setRenderTarget(this.diffusePass.target);
      renderer.render(this.diffusePass.scene, camera);
      this.diffuseVersion = this.lightingVersion;
    }
    renderer.setRenderTarget(this.target);
    renderer.render(this.passScene, camera);
    renderer.setRenderTarget(previous);
    renderer.autoClear = autoClear;
    renderer.xr.enabled = xr;
    for (const o of this.objects) {
      if (!o.points.visible) continue;
      o.litVersion = this.lightingVersion;
      o.eye = (o.eye ?? new THREE.Vector3()).copy(eye);
    }
  }

  /** Once: float render targets, and every texture within the GPU's size limit. */
  private check(renderer: THREE.WebGLRenderer): void {
    if (this.checked) return;
    if (!renderer.extensions.has("EXT_color_buffer_float")) {
      throw new Error("This browser cannot render to float textures (EXT_color_buffer_float); the viewport needs it.");
    }
    const max = renderer.capabilities.maxTextureSize;
    for (const [what, w, h] of this.sizes) {
      if (w > max || h > max) throw new Error(`The scene is too large for this GPU: its ${what} texture is ${w} x ${h}, the limit is ${max}.`);
    }
    this.checked = true;
  }
}
