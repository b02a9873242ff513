// The viewport's PRT shading: every vertex's radiance computed on the GPU exactly as the
// engine's SceneTransfer.radiance (docs/viewport.md), view-dependent glossy term included.
//
// A pass draws each scene vertex as a point into its own texel of an RGBA32F target, with
// radiance.glsl; the meshes read their vertices' texels and apply exposure and sRGB. The
// pass reruns for glossy objects when the eye moves and for all when the lights change; it
// runs from the meshes' onBeforeRender (a nested render, as three's Reflector does), so a
// frame costs no CPU work beyond uniforms. readbackRadiance runs it and reads the target.

import * as THREE from "three";
import brdfGlsl from "./brdf.glsl?raw";
import meshFrag from "./mesh.frag.glsl?raw";
import meshVert from "./mesh.vert.glsl?raw";
import passFrag from "./pass.frag.glsl?raw";
import passVert from "./pass.vert.glsl?raw";
import radianceGlsl from "./radiance.glsl?raw";
import { lightChunks, partDefines } from "./chunks";
import { ArrayInput, PrtMeta, PrtObjectMeta, arrayView, dataTexture, floatVolume } from "./data";

export type { PrtMeta, PrtObjectMeta } from "./data";

export interface PrtScene {
  group: THREE.Group;
  meshes: THREE.Mesh[];
  setLighting(coeffs: Float32Array, extra?: Record<string, ArrayInput>): void;
  setExposure(stops: number): void;
  /** Plate mode: ground meshes show `plate` (the backdrop's texture, row 0 at the top), darkened
   * by the object's shadow when `shadowCatcher`; null: they are shaded as any object. */
  setPlate(plate: THREE.Texture | null, shadowCatcher: boolean): void;
  /** The ground's radiance without the object (albedo / pi * (groundUnoccluded . L)), or null
   * when the scene frame has no flat ground. */
  groundWithout(): [number, number, number] | null;
  readbackRadiance(renderer: THREE.WebGLRenderer, camera: THREE.Camera): Float32Array;
  dispose(): void;
}

interface PrtObject {
  meta: PrtObjectMeta;
  mesh: THREE.Mesh;
  points: THREE.Points;
  pass: THREE.ShaderMaterial;
  textures: THREE.Texture[];
  litVersion: number;
  eye: THREE.Vector3 | null;
}

const LIGHT_ROWS = 5; // coefficients, centres, then D-packed coefficients of r, g and b

export function buildPrtScene(metaIn: unknown, arrays: Record<string, ArrayInput>): PrtScene {
  const meta = metaIn as PrtMeta;
  if (!meta || meta.version !== 2) throw new Error(`PRT: unsupported scene data version ${String(meta?.version)}`);
  const get = <T extends ArrayBufferView>(name: string): T => {
    if (!(name in arrays)) throw new Error(`PRT: the scene frame has no array '${name}'`);
    return arrayView(arrays[name]) as T;
  };
  const n = meta.lights;
  const width = meta.diffuseWidth;
  const height = Math.max(1, Math.ceil(meta.vertices / width));
  const target = new THREE.WebGLRenderTarget(width, height, {
    type: THREE.FloatType, format: THREE.RGBAFormat, depthBuffer: false, stencilBuffer: false,
    minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false,
  });
  // shared data textures
  const d = meta.diffuse;
  const dTex = dataTexture(get<Uint16Array>("diffuse"), d.width, d.height, THREE.RGBAFormat, THREE.HalfFloatType);
  const lightsWidth = Math.max(n, d.texels);
  const lightsData = new Float32Array(lightsWidth * LIGHT_ROWS * 4);
  const centres = get<Float32Array>("centres");
  for (let j = 0; j < n; j++) lightsData.set(centres.subarray(3 * j, 3 * j + 3), (lightsWidth + j) * 4);
  const lightsTex = dataTexture(lightsData, lightsWidth, LIGHT_ROWS, THREE.RGBAFormat, THREE.FloatType);
  const dirs = get<Float32Array>("directions");
  const dirData = new Float32Array(meta.directions * 4);
  for (let k = 0; k < meta.directions; k++) dirData.set(dirs.subarray(3 * k, 3 * k + 3), 4 * k);
  const dirTex = dataTexture(dirData, meta.directions, 1, THREE.RGBAFormat, THREE.FloatType);
  const blocked = get<Uint16Array>("blocked");
  const blockedTex = dataTexture(blocked, meta.blockedWidth, blocked.length / meta.blockedWidth,
    THREE.RedIntegerFormat, THREE.UnsignedShortType, "R16UI");
  // G_j(w_k) = exp(lambda (xi_j . w_k - 1)), four lights a texel
  const groups = Math.ceil(n / 4);
  const lobes = new Float32Array(groups * 4 * meta.directions);
  for (let k = 0; k < meta.directions; k++) {
    for (let j = 0; j < n; j++) {
      const c = centres[3 * j] * dirs[3 * k] + centres[3 * j + 1] * dirs[3 * k + 1] + centres[3 * j + 2] * dirs[3 * k + 2];
      lobes[k * groups * 4 + j] = Math.exp(meta.sharpness * (c - 1));
    }
  }
  const lobesTex = dataTexture(lobes, groups, meta.directions, THREE.RGBAFormat, THREE.FloatType);
  const shared = [dTex, lightsTex, dirTex, blockedTex, lobesTex];

  const positions = get<Float32Array>("positions");
  const normals = get<Float32Array>("normals");
  const indices = get<Uint32Array>("indices");
  const albedo = get<Float32Array>("albedo");
  const colours = get<Float32Array>("lobeColours");
  const weights = get<Float32Array>("levelWeights");
  const ranges = get<Uint32Array>("blockRange");
  // the shadow catcher's data (meta.ground: the one flat Lambertian ground, else null)
  const groundIndex = meta.ground && "shadowed" in arrays && "groundUnoccluded" in arrays ? meta.ground.object : -1;
  const shadowed = groundIndex >= 0 ? get<Uint8Array>("shadowed") : null;
  const unoccluded = groundIndex >= 0 ? get<Float32Array>("groundUnoccluded") : null;
  if (unoccluded && unoccluded.length !== n) throw new Error(`PRT: groundUnoccluded has ${unoccluded.length} values for ${n} lights`);
  let without: [number, number, number] | null = null;

  const group = new THREE.Group();
  group.name = "prt";
  const objects: PrtObject[] = [];
  let lightingVersion = 0;
  let exposure = 1;

  const passScene = new THREE.Scene();
  const viewport = new THREE.Vector4();
  for (const [index, om] of meta.objects.entries()) {
    const v0 = om.vertexOffset, v1 = v0 + om.vertexCount;
    const geometry = new THREE.BufferGeometry();
    const attr = (a: Float32Array | Uint32Array, size: number) => new THREE.BufferAttribute(a.subarray(v0 * size, v1 * size), size);
    geometry.setAttribute("position", attr(positions, 3));
    geometry.setAttribute("normal", attr(normals, 3));
    const passGeometry = new THREE.BufferGeometry();
    passGeometry.setAttribute("position", geometry.getAttribute("position"));
    passGeometry.setAttribute("normal", geometry.getAttribute("normal"));
    passGeometry.setAttribute("prtAlbedo", attr(albedo, 3));
    const local = new Uint32Array(om.faceCount * 3);
    const faces = indices.subarray(om.faceOffset * 3, (om.faceOffset + om.faceCount) * 3);
    for (let i = 0; i < local.length; i++) local[i] = faces[i] - v0;
    geometry.setIndex(new THREE.BufferAttribute(local, 1));
    geometry.computeBoundingSphere();
    geometry.computeBoundingBox();

    const uniforms: Record<string, THREE.IUniform> = {
      prtD: { value: dTex },
      prtDLayout: { value: new THREE.Vector2(d.texels, d.perRow) },
      prtLights: { value: lightsTex },
      prtLightCount: { value: n },
      prtVertexOffset: { value: v0 },
      prtTarget: { value: new THREE.Vector2(width, height) },
    };
    const defines: Record<string, string | number> = {};
    const textures: THREE.Texture[] = [];
    if (om.glossy) {
      const levels = om.levels ?? [];
      if (levels.length < 1 || levels.length > 4) throw new Error(`PRT: object '${om.name}' has ${levels.length} roughness levels`);
      const cols = colours.subarray(v0 * 12, v1 * 12);
      const inter = new THREE.InterleavedBuffer(cols, 12);
      for (let p = 0; p < 4; p++) passGeometry.setAttribute(`prtColour${p}`, new THREE.InterleavedBufferAttribute(inter, 3, 3 * p));
      passGeometry.setAttribute("prtLevelWeights", attr(weights, 4));
      const range = attr(ranges, 2);
      range.gpuType = THREE.IntType;
      passGeometry.setAttribute("prtBlockRange", range);
      const atlasShape = om.glossyShape;
      const glossyTex = floatVolume(get<Float32Array>(om.glossyArray), atlasShape);
      textures.push(glossyTex);
      const brdf = om.brdf;
      Object.assign(defines, {
        PRT_GLOSSY: 1, PRT_LEVELS: levels.length, PRT_BRDF: brdf.id,
        PRT_MAX_BLOCKED: Math.max(1, om.maxBlocked), ...partDefines(om.components ?? 4),
      });
      const params = brdf.params.map((p) => new THREE.Vector4(p[0], p[1], p[2], p[3]));
      Object.assign(uniforms, {
        prtBlocked: { value: blockedTex },
        prtDirections: { value: dirTex },
        prtLobes: { value: lobesTex },
        prtQuadrature: { value: 4 * Math.PI / meta.directions },
        prtGlossy: { value: glossyTex },
        prtLevelShape: { value: levels.map((l) => new THREE.Vector4(l.nO, l.nXi, l.nPhi, l.thetaMax)) },
        prtLevelZ: { value: levels.map((l) => l.z) },
        prtBrdf: { value: params },
      });
      if (brdf.transmittance) uniforms.prtTransmittance = { value: brdf.transmittance };
      if (brdf.array && brdf.bins) {
        const [nh, nd, np] = brdf.bins;
        const table = floatVolume(get<Float32Array>(brdf.array), [levels.length * nh, nd, np]);
        textures.push(table);
        uniforms.prtBrdfTable = { value: table };
        uniforms.prtBrdfBins = { value: new THREE.Vector3(np, nd, nh) };
      }
    }
    const pass = new THREE.ShaderMaterial({
      name: `prt-pass:${om.name}`,
      glslVersion: THREE.GLSL3,
      defines,
      uniforms,
      vertexShader: passVert.replace("#include <prt_radiance>", radianceGlsl
        .replace("#include <prt_brdf>", brdfGlsl)
        .replace("#pragma prt_light_chunks", om.glossy ? lightChunks(n, (om.levels ?? []).length > 1) : "")),
      fragmentShader: passFrag,
      depthTest: false,
      depthWrite: false,
      blending: THREE.NoBlending,
    });
    const points = new THREE.Points(passGeometry, pass);
    points.frustumCulled = false;
    passScene.add(points);

    const meshUniforms: Record<string, THREE.IUniform> = {
      prtRadianceMap: { value: target.texture },
      prtTargetWidth: { value: width },
      prtVertexOffset: { value: v0 },
      prtExposure: { value: exposure },
    };
    const meshDefines: Record<string, number> = {};
    if (om.ground) {
      // every ground shows the plate in plate mode; only the flat one catches the shadow
      meshDefines.PRT_GROUND = 1;
      const flags = index === groundIndex && shadowed ? shadowed.subarray(v0, v1) : new Uint8Array(om.vertexCount);
      geometry.setAttribute("prtShadowed", new THREE.BufferAttribute(flags, 1, false));
      Object.assign(meshUniforms, {
        prtPlateMode: { value: 0 },
        prtPlate: { value: null },
        prtViewport: { value: viewport },
        prtWithout: { value: new THREE.Vector3() },
      });
    }
    const material = new THREE.ShaderMaterial({
      name: `prt:${om.name}`,
      glslVersion: THREE.GLSL3,
      defines: meshDefines,
      uniforms: meshUniforms,
      vertexShader: meshVert,
      fragmentShader: meshFrag,
      toneMapped: false,
    });
    const mesh = new THREE.Mesh(geometry, material);
    mesh.name = om.name;
    mesh.userData.prt = { vertexOffset: v0, glossy: om.glossy, ground: om.ground, catchesShadow: index === groundIndex };
    mesh.onBeforeRender = (renderer, _scene, camera) => {
      update(renderer, camera, false);
      if (om.ground) renderer.getCurrentViewport(viewport); // the plate's screen uv
    };
    group.add(mesh);
    objects.push({ meta: om, mesh, points, pass, textures, litVersion: -1, eye: null });
  }

  const sizes: [string, number, number][] = [
    ["diffuse transfer", d.width, d.height], ["blocked directions", meta.blockedWidth, blocked.length / meta.blockedWidth],
    ["lobes", groups, meta.directions], ["radiance", width, height], ["lights", lightsWidth, LIGHT_ROWS],
  ];
  let checked = false;
  function check(renderer: THREE.WebGLRenderer): void {
    if (checked) return;
    if (!renderer.extensions.has("EXT_color_buffer_float")) {
      throw new Error("This browser cannot render to float textures (EXT_color_buffer_float); the viewport needs it.");
    }
    const max = renderer.capabilities.maxTextureSize;
    for (const [what, w, h] of sizes) {
      if (w > max || h > max) throw new Error(`The scene is too large for this GPU: its ${what} texture is ${w} x ${h}, the limit is ${max}.`);
    }
    checked = true;
  }

  const eye = new THREE.Vector3();
  function update(renderer: THREE.WebGLRenderer, camera: THREE.Camera, force: boolean): void {
    if (lightingVersion === 0) return; // no lights yet: the target holds nothing to show
    eye.setFromMatrixPosition(camera.matrixWorld);
    let dirty = 0;
    for (const o of objects) {
      const stale = force || o.litVersion !== lightingVersion || (o.meta.glossy && !(o.eye && o.eye.equals(eye)));
      o.points.visible = stale;
      if (stale) dirty++;
    }
    if (dirty === 0) return;
    check(renderer);
    const previous = renderer.getRenderTarget();
    const autoClear = renderer.autoClear;
    const xr = renderer.xr.enabled;
    renderer.autoClear = false;
    renderer.xr.enabled = false;
    renderer.setRenderTarget(target);
    renderer.render(passScene, camera);
    renderer.setRenderTarget(previous);
    renderer.autoClear = autoClear;
    renderer.xr.enabled = xr;
    for (const o of objects) {
      if (!o.points.visible) continue;
      o.litVersion = lightingVersion;
      o.eye = (o.eye ?? new THREE.Vector3()).copy(eye);
    }
  }

  return {
    group,
    meshes: objects.map((o) => o.mesh),
    setLighting(coeffsIn: Float32Array | ArrayInput) {
      const coeffs = arrayView(coeffsIn as ArrayInput) as Float32Array;
      if (coeffs.length !== n * 3) throw new Error(`PRT: ${coeffs.length / 3} light coefficients for a ${n}-light scene`);
      const t = d.texels;
      for (let j = 0; j < n; j++) {
        lightsData.set(coeffs.subarray(3 * j, 3 * j + 3), 4 * j);
        for (let c = 0; c < 3; c++) lightsData[((2 + c) * lightsWidth + (j >> 2)) * 4 + (j & 3)] = coeffs[3 * j + c];
      }
      for (let j = n; j < 4 * t; j++) for (let c = 0; c < 3; c++) lightsData[((2 + c) * lightsWidth + (j >> 2)) * 4 + (j & 3)] = 0;
      lightsTex.needsUpdate = true;
      lightingVersion++;
      if (unoccluded && groundIndex >= 0) {
        // the shader's diffuse formula on the unoccluded row: albedo / pi * sum_j row_j l_j
        const a = meta.objects[groundIndex].vertexOffset * 3;
        const sum = [0, 0, 0];
        for (let j = 0; j < n; j++) for (let c = 0; c < 3; c++) sum[c] += unoccluded[j] * coeffs[3 * j + c];
        without = [0, 1, 2].map((c) => (sum[c] * albedo[a + c]) / Math.PI) as [number, number, number];
        const mesh = objects[groundIndex].mesh;
        (mesh.material as THREE.ShaderMaterial).uniforms.prtWithout.value.set(...without);
      }
    },
    setPlate(plate: THREE.Texture | null, shadowCatcher: boolean) {
      for (const o of objects) {
        if (!o.meta.ground) continue;
        const u = (o.mesh.material as THREE.ShaderMaterial).uniforms;
        u.prtPlate.value = plate;
        u.prtPlateMode.value = plate === null ? 0 : shadowCatcher && o.mesh.userData.prt.catchesShadow ? 2 : 1;
      }
    },
    groundWithout() {
      return without ? [...without] : null;
    },
    setExposure(stops: number) {
      exposure = Math.pow(2, stops);
      for (const o of objects) (o.mesh.material as THREE.ShaderMaterial).uniforms.prtExposure.value = exposure;
    },
    readbackRadiance(renderer: THREE.WebGLRenderer, camera: THREE.Camera): Float32Array {
      camera.updateMatrixWorld();
      update(renderer, camera, true);
      const pixels = new Float32Array(width * height * 4);
      renderer.readRenderTargetPixels(target, 0, 0, width, height, pixels);
      const out = new Float32Array(meta.vertices * 3);
      for (let v = 0; v < meta.vertices; v++) {
        out[3 * v] = pixels[4 * v];
        out[3 * v + 1] = pixels[4 * v + 1];
        out[3 * v + 2] = pixels[4 * v + 2];
      }
      return out;
    },
    dispose() {
      for (const o of objects) {
        o.mesh.geometry.dispose();
        (o.mesh.material as THREE.Material).dispose();
        o.points.geometry.dispose();
        o.pass.dispose();
        for (const t of o.textures) t.dispose();
      }
      for (const t of shared) t.dispose();
      target.dispose();
    },
  };
}
