// One scene object as the viewport draws it: a point cloud for the radiance pass (each vertex
// into its own texel of the radiance target, with radiance.glsl) and the mesh that reads its
// vertices' texels back and applies exposure and sRGB (and, on a ground, the plate).

import * as THREE from "three";
import brdfGlsl from "./brdf.glsl?raw";
import meshFrag from "./mesh.frag.glsl?raw";
import meshVert from "./mesh.vert.glsl?raw";
import passFrag from "./pass.frag.glsl?raw";
import passVert from "./pass.vert.glsl?raw";
import radianceGlsl from "./radiance.glsl?raw";
import { lightChunks, partDefines } from "./chunks";
import { dataTexture, floatVolume, type PrtGlossyObject, type PrtMeta, type PrtObjectMeta } from "./data";
import { emptyFixedTextures, type FixedLayer } from "./fixed";

export interface PrtObject {
  meta: PrtObjectMeta;
  mesh: THREE.Mesh;
  points: THREE.Points;
  pass: THREE.ShaderMaterial;
  /** The object's own textures (glossy transfer, BRDF table), disposed with it. */
  textures: THREE.Texture[];
  /** The lighting version its texels hold (-1: none yet). */
  litVersion: number;
  /** The eye its glossy texels were computed for. */
  eye: THREE.Vector3 | null;
}

/** What every object shares: the scene's data, its textures and the radiance target. */
export interface ObjectContext {
  meta: PrtMeta;
  /** The scene frame's per-vertex and per-face arrays, whole. */
  arrays: SceneArrays;
  /** Any other array of the frame, by name. */
  get<T extends ArrayBufferView>(name: string): T;
  diffuse: THREE.Texture;
  lights: THREE.Texture;
  directions: THREE.Texture;
  blocked: THREE.Texture;
  lobes: THREE.Texture;
  target: THREE.WebGLRenderTarget;
  /** The glossy bounce's data (meta.bounce): every vertex's position and diffuse radiance
   * (the diffuse pass's target), every triangle's corners; null without interreflection. */
  bounce: { positions: THREE.Texture; faces: THREE.Texture; diffuse: THREE.WebGLRenderTarget } | null;
  /** The ground's viewport (the plate's screen uv), filled before each draw. */
  viewport: THREE.Vector4;
  /** The flat ground that catches the shadow (its index), or -1. */
  groundIndex: number;
  /** Per-vertex: in the object's shadow (the shadow catcher's vertices). */
  shadowed: Uint8Array | null;
  /** The base HDRI's fixed layer: the buffers its attributes view (fixed.ts). */
  fixed: FixedLayer;
  /** The fine lobes' diffuse radiance per vertex (vertices, 3), zero without (PrtScene.setFine). */
  fineDiffuse: Float32Array;
}

export interface SceneArrays {
  positions: Float32Array;
  normals: Float32Array;
  indices: Uint32Array;
  albedo: Float32Array;
  lobeColours: Float32Array;
  levelWeights: Float32Array;
  blockRange: Uint32Array;
}

export function buildObject(ctx: ObjectContext, index: number, om: PrtObjectMeta): PrtObject {
  const { meta } = ctx;
  const v0 = om.vertexOffset, v1 = v0 + om.vertexCount;
  const geometry = new THREE.BufferGeometry();
  const attr = (a: Float32Array | Uint32Array, size: number) => new THREE.BufferAttribute(a.subarray(v0 * size, v1 * size), size);
  geometry.setAttribute("position", attr(ctx.arrays.positions, 3));
  geometry.setAttribute("normal", attr(ctx.arrays.normals, 3));
  const passGeometry = new THREE.BufferGeometry();
  passGeometry.setAttribute("position", geometry.getAttribute("position"));
  passGeometry.setAttribute("normal", geometry.getAttribute("normal"));
  passGeometry.setAttribute("prtAlbedo", attr(ctx.arrays.albedo, 3));
  const local = new Uint32Array(om.faceCount * 3);
  const faces = ctx.arrays.indices.subarray(om.faceOffset * 3, (om.faceOffset + om.faceCount) * 3);
  for (let i = 0; i < local.length; i++) local[i] = faces[i] - v0;
  geometry.setIndex(new THREE.BufferAttribute(local, 1));
  geometry.computeBoundingSphere();
  geometry.computeBoundingBox();

  const d = meta.diffuse;
  const uniforms: Record<string, THREE.IUniform> = {
    prtD: { value: ctx.diffuse },
    prtDLayout: { value: new THREE.Vector2(d.texels, d.perRow) },
    prtLights: { value: ctx.lights },
    prtLightCount: { value: meta.lights },
    prtVertexOffset: { value: v0 },
    prtTarget: { value: new THREE.Vector2(ctx.target.width, ctx.target.height) },
  };
  // the fixed layer (fixed.ts): compiled in always, shown by prtFixedWeight
  const defines: Record<string, string | number> = { PRT_FIXED: 1 };
  passGeometry.setAttribute("prtFixedDiffuse", attr(ctx.fixed.diffuse, 3));
  uniforms.prtFixedWeight = { value: 0 };
  // a refined design's fine lobes (PrtScene.setFine): compiled in always, none until set
  defines.PRT_FINE = 1;
  passGeometry.setAttribute("prtFineDiffuse", attr(ctx.fineDiffuse, 3));
  const textures: THREE.Texture[] = [];
  if (om.glossy) addGlossy(ctx, om, passGeometry, attr, uniforms, defines, textures);
  const pass = new THREE.ShaderMaterial({
    name: `prt-pass:${om.name}`,
    glslVersion: THREE.GLSL3,
    defines,
    uniforms,
    vertexShader: passVert.replace("#include <prt_radiance>", radianceGlsl
      .replace("#include <prt_brdf>", brdfGlsl)
      .replace("#pragma prt_light_chunks", om.glossy ? lightChunks(meta.lights, (om.levels ?? []).length > 1) : "")),
    fragmentShader: passFrag,
    depthTest: false,
    depthWrite: false,
    blending: THREE.NoBlending,
  });
  const points = new THREE.Points(passGeometry, pass);
  points.frustumCulled = false;

  const meshUniforms: Record<string, THREE.IUniform> = {
    prtRadianceMap: { value: ctx.target.texture },
    prtTargetWidth: { value: ctx.target.width },
    prtVertexOffset: { value: v0 },
    prtExposure: { value: 1 },
  };
  const meshDefines: Record<string, number> = {};
  if (om.ground) {
    // every ground shows the plate in plate mode; only the flat one catches the shadow
    meshDefines.PRT_GROUND = 1;
    const flags = index === ctx.groundIndex && ctx.shadowed ? ctx.shadowed.subarray(v0, v1) : new Uint8Array(om.vertexCount);
    geometry.setAttribute("prtShadowed", new THREE.BufferAttribute(flags, 1, false));
    Object.assign(meshUniforms, {
      prtPlateMode: { value: 0 },
      prtPlate: { value: null },
      prtViewport: { value: ctx.viewport },
      prtWithout: { value: new THREE.Vector3() },
      prtFade: { value: new THREE.Vector4() }, // set by the scene (view/groundFade.ts)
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
    // a ground fades into the backdrop: blended, and drawn before the other blended things
    transparent: om.ground,
  });
  const mesh = new THREE.Mesh(geometry, material);
  if (om.ground) mesh.renderOrder = -1;
  mesh.name = om.name;
  mesh.userData.prt = { vertexOffset: v0, glossy: om.glossy, ground: om.ground, catchesShadow: index === ctx.groundIndex };
  return { meta: om, mesh, points, pass, textures, litVersion: -1, eye: null };
}

/** The diffuse pass (the glossy bounce's hit radiance): every scene vertex's albedo / pi D l,
 * plus prtFixedWeight times the fixed layer's diffuse radiance, into its texel of `target`,
 * the radiance pass's layout. */
export function buildDiffusePass(ctx: ObjectContext, target: THREE.WebGLRenderTarget): THREE.Points {
  const { meta, arrays } = ctx;
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(arrays.positions, 3));
  geometry.setAttribute("normal", new THREE.BufferAttribute(arrays.normals, 3));
  geometry.setAttribute("prtAlbedo", new THREE.BufferAttribute(arrays.albedo, 3));
  geometry.setAttribute("prtFixedDiffuse", new THREE.BufferAttribute(ctx.fixed.diffuse, 3));
  const d = meta.diffuse;
  const material = new THREE.ShaderMaterial({
    name: "prt-diffuse-pass",
    glslVersion: THREE.GLSL3,
    defines: { PRT_FIXED: 1 },
    uniforms: {
      prtFixedWeight: { value: 0 },
      prtD: { value: ctx.diffuse },
      prtDLayout: { value: new THREE.Vector2(d.texels, d.perRow) },
      prtLights: { value: ctx.lights },
      prtLightCount: { value: meta.lights },
      prtVertexOffset: { value: 0 },
      prtTarget: { value: new THREE.Vector2(target.width, target.height) },
    },
    vertexShader: passVert.replace("#include <prt_radiance>", radianceGlsl.replace("#include <prt_brdf>", "")),
    fragmentShader: passFrag,
    depthTest: false,
    depthWrite: false,
    blending: THREE.NoBlending,
  });
  const points = new THREE.Points(geometry, material);
  points.frustumCulled = false;
  return points;
}

/** The glossy part of an object's pass: its transfer levels, BRDF and blocked directions. */
function addGlossy(ctx: ObjectContext, om: PrtGlossyObject, passGeometry: THREE.BufferGeometry,
  attr: (a: Float32Array | Uint32Array, size: number) => THREE.BufferAttribute,
  uniforms: Record<string, THREE.IUniform>, defines: Record<string, string | number>, textures: THREE.Texture[]): void {
  const { meta } = ctx;
  const v0 = om.vertexOffset, v1 = v0 + om.vertexCount;
  const levels = om.levels ?? [];
  if (levels.length < 1 || levels.length > 4) throw new Error(`PRT: object '${om.name}' has ${levels.length} roughness levels`);
  const cols = ctx.arrays.lobeColours.subarray(v0 * 12, v1 * 12);
  const inter = new THREE.InterleavedBuffer(cols, 12);
  for (let p = 0; p < 4; p++) passGeometry.setAttribute(`prtColour${p}`, new THREE.InterleavedBufferAttribute(inter, 3, 3 * p));
  passGeometry.setAttribute("prtLevelWeights", attr(ctx.arrays.levelWeights, 4));
  const range = attr(ctx.arrays.blockRange, 2);
  range.gpuType = THREE.IntType;
  passGeometry.setAttribute("prtBlockRange", range);
  const glossyTex = floatVolume(ctx.get<Float32Array>(om.glossyArray), om.glossyShape);
  textures.push(glossyTex);
  const brdf = om.brdf;
  Object.assign(defines, {
    PRT_GLOSSY: 1, PRT_LEVELS: levels.length, PRT_BRDF: brdf.id,
    PRT_MAX_BLOCKED: Math.max(1, om.maxBlocked), PRT_DIRECTIONS: meta.directions,
    ...partDefines(om.components ?? 4),
  });
  Object.assign(uniforms, {
    prtBlocked: { value: ctx.blocked },
    prtBlockedBits: { value: meta.blockedBits },
    prtDirections: { value: ctx.directions },
    prtLobes: { value: ctx.lobes },
    prtQuadrature: { value: 4 * Math.PI / meta.directions },
    prtGlossy: { value: glossyTex },
    prtLevelShape: { value: levels.map((l) => new THREE.Vector4(l.nO, l.nXi, l.nPhi, l.thetaMax)) },
    prtLevelZ: { value: levels.map((l) => l.z) },
    prtBrdf: { value: brdf.params.map((p) => new THREE.Vector4(p[0], p[1], p[2], p[3])) },
  });
  passGeometry.setAttribute("prtFixedIrradiance", attr(ctx.fixed.irradiance, 3));
  const empty = emptyFixedTextures();
  textures.push(empty.maps, empty.albedo, empty.peaks, empty.peakBlocked, empty.power);
  Object.assign(uniforms, {
    prtFixedMaps: { value: empty.maps },
    prtFixedAlbedo: { value: empty.albedo },
    prtFixedMapY: { value: new THREE.Vector4(-1, -1, -1, -1) },
    prtFixedPower: { value: empty.power },
    prtFixedMapSize: { value: new THREE.Vector2(1, 2) },
    prtFixedPeaks: { value: empty.peaks },
    prtFixedPeakBlocked: { value: empty.peakBlocked },
    prtFixedPeakCount: { value: 0 },
    prtFixedPeakWords: { value: 1 },
    prtFixedSampled: { value: new THREE.Vector4() },
    prtFixedLevel: { value: 0 },
    prtFixedFiltered: { value: new THREE.Vector4() },
    prtFixedFis: { value: new THREE.Vector4() },
  });
  const fine = dataTexture(new Float32Array(8), 1, 2, THREE.RGBAFormat, THREE.FloatType);
  const fineGlossy = floatVolume(new Float32Array(4), [1, 1, 1]);
  textures.push(fine, fineGlossy);
  Object.assign(uniforms, {
    prtFine: { value: fine },
    prtFineCount: { value: 0 },
    prtFineHorizon: { value: 0 },
    prtFineGlossy: { value: fineGlossy },
    prtFineLevelShape: { value: levels.map(() => new THREE.Vector4(1, 1, 1, 1)) },
    prtFineLevelZ: { value: levels.map(() => 0) },
    prtFineReachCos: { value: 1 },
    prtFineBroad: { value: new THREE.Vector4() },
  });
  if (ctx.bounce) {
    defines.PRT_BOUNCE = 1;
    Object.assign(uniforms, {
      prtPositions: { value: ctx.bounce.positions },
      prtFaces: { value: ctx.bounce.faces },
      prtDiffuseMap: { value: ctx.bounce.diffuse.texture },
      prtDiffuseWidth: { value: ctx.bounce.diffuse.width },
      prtRayOffset: { value: meta.rayOffset },
    });
  }
  if (brdf.transmittance) uniforms.prtTransmittance = { value: brdf.transmittance };
  if (brdf.array && brdf.bins) {
    const [nh, nd, np] = brdf.bins;
    const table = floatVolume(ctx.get<Float32Array>(brdf.array), [levels.length * nh, nd, np]);
    textures.push(table);
    uniforms.prtBrdfTable = { value: table };
    uniforms.prtBrdfBins = { value: new THREE.Vector3(np, nd, nh) };
  }
}
