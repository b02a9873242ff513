// Per-vertex PRT radiance, the engine's SceneTransfer.radiance (envpaint/transfer.py):
//
//   L_c(x, w_o) = albedo_c / pi  sum_j D[x, j] l_jc
//               + sum_p colour_pc sum_j l_jc max(B_p(w_o; n, xi_j) - Bl_pj, 0)
//   Bl_pj       = (4 pi / 2K) sum_{k blocked at x} G_j(w_k) f_p(w_k, w_o) cos_k
//
// B comes from the engine's glossy table (trilinear, clamped, as map_coordinates(order=1,
// mode="nearest")), the blocked sum from the precompute's blocked ray directions, per light,
// since the engine clamps each light's glossy transfer at zero. Mirrored step by step by
// envpaint/server/gpu_reference.py. Defines: PRT_GLOSSY, PRT_LEVELS, PRT_BRDF, PRT_MAX_BLOCKED,
// and PRT_PART / PRT_SWIZZLE / PRT_WIDEN: the type holding the material's C components.

precision highp float;
precision highp int;
precision highp sampler2D;
precision highp usampler2D;
precision highp sampler3D;

uniform sampler2D prtD;          // RGBA16F: D, 4 lights a texel, a vertex's texels in one row
uniform ivec2 prtDLayout;        // texels per vertex, vertices per row
uniform sampler2D prtLights;     // RGBA32F rows: 0 coefficients, 1 centres, 2-4 D-packed r, g, b
uniform int prtLightCount;
uniform int prtVertexOffset;     // this object's first vertex in the scene
in vec3 prtAlbedo;

#ifdef PRT_GLOSSY
#include <prt_brdf>
uniform usampler2D prtBlocked;   // R16UI: blocked direction indices, 4096 a row
uniform sampler2D prtDirections; // RGBA32F (2K, 1): the precompute's Fibonacci directions
uniform sampler2D prtLobes;      // RGBA32F (n / 4, 2K): G_j(w_k), lights 4t .. 4t + 3 at (t, k)
uniform float prtQuadrature;     // 4 pi / 2K
uniform sampler3D prtGlossy;     // RGBA32F atlas of the levels' B tables
uniform vec4 prtLevelShape[PRT_LEVELS]; // n_o, n_xi, n_phi, theta_max
uniform int prtLevelZ[PRT_LEVELS];
in vec4 prtLevelWeights;
in vec3 prtColour0;
in vec3 prtColour1;
in vec3 prtColour2;
in vec3 prtColour3;
in uvec2 prtBlockRange;

vec4 glossyTexel(int x, int y, int z) { return texelFetch(prtGlossy, ivec3(x, y, z), 0); }

// B (one value per component) of level `level` at angles theta_o, theta_xi, dphi
vec4 unoccluded(int level, float thetaO, float thetaXi, float dphi) {
  vec4 s = prtLevelShape[level];
  vec3 c = vec3(dphi * ((s.z - 1.0) / PI), thetaXi * ((s.y - 1.0) / s.w), thetaO * ((s.x - 1.0) / (0.5 * PI)));
  c = clamp(c, vec3(0.0), s.zyx - 1.0);
  vec3 lo = floor(c);
  vec3 t = c - lo;
  ivec3 i0 = ivec3(lo);
  ivec3 i1 = min(i0 + 1, ivec3(s.zyx) - 1);
  int z0 = i0.z + prtLevelZ[level], z1 = i1.z + prtLevelZ[level];
  vec4 a = mix(mix(glossyTexel(i0.x, i0.y, z0), glossyTexel(i1.x, i0.y, z0), t.x),
               mix(glossyTexel(i0.x, i1.y, z0), glossyTexel(i1.x, i1.y, z0), t.x), t.y);
  vec4 b = mix(mix(glossyTexel(i0.x, i0.y, z1), glossyTexel(i1.x, i0.y, z1), t.x),
               mix(glossyTexel(i0.x, i1.y, z1), glossyTexel(i1.x, i1.y, z1), t.x), t.y);
  return mix(a, b, t.z);
}

// per-vertex state shared by the generated light chunks
vec3 gN, gWo, gTo;
float gCosO, gThetaO, gSinO2, gWa, gWb;
int gLa, gLb;
vec3 acc0, acc1, acc2, acc3;

// light j with blocked sums blA, blB (levels a, b): add l_j max(B - Bl, 0)
void shadeLight(int j, vec4 blA, vec4 blB) {
  vec3 l = texelFetch(prtLights, ivec2(j, 0), 0).rgb;
  vec3 xi = texelFetch(prtLights, ivec2(j, 1), 0).xyz;
  // the engine's angles, via atan2 of (|cross|, dot): acos loses ~1e-4 rad near 0 in float32,
  // which occluded places, where B and the blocked sum nearly cancel, magnify
  float cosXi = dot(gN, xi);
  float thetaXi = atan(length(cross(gN, xi)), cosXi);
  vec3 tXi = xi - cosXi * gN;
  float sin2 = gSinO2 * dot(tXi, tXi);
  float dphi = sin2 > 1e-18 ? atan(length(cross(gTo, tXi)), dot(gTo, tXi)) : 0.0;
  vec4 g = gWa * max(unoccluded(gLa, gThetaO, thetaXi, dphi) - blA, 0.0);
#if PRT_LEVELS > 1
  if (gLb >= 0) g += gWb * max(unoccluded(gLb, gThetaO, thetaXi, dphi) - blB, 0.0);
#endif
  acc0 += g.x * l;
  acc1 += g.y * l;
  acc2 += g.z * l;
  acc3 += g.w * l;
}

vec3 glossyRadiance(vec3 n, vec3 wo, float cosO) {
  // the (at most two) roughness levels this vertex blends
  int la = 0, lb = -1;
  float wa = prtLevelWeights.x, wb = 0.0;
#if PRT_LEVELS > 1
  la = -1;
  for (int i = 0; i < PRT_LEVELS; i++) {
    float w = prtLevelWeights[i];
    if (w == 0.0) continue;
    if (la < 0) { la = i; wa = w; } else if (lb < 0) { lb = i; wb = w; }
  }
  if (la < 0) return vec3(0.0);
#endif
  // the vertex's blocked directions and the BRDF there, times the quadrature weight
  int bk[PRT_MAX_BLOCKED];
  PRT_PART bcA[PRT_MAX_BLOCKED]; // only the material's components: float to vec4
#if PRT_LEVELS > 1
  PRT_PART bcB[PRT_MAX_BLOCKED];
#endif
  int start = int(prtBlockRange.x);
  int count = min(int(prtBlockRange.y), PRT_MAX_BLOCKED);
  for (int i = 0; i < count; i++) {
    int e = start + i;
    int k = int(texelFetch(prtBlocked, ivec2(e % 4096, e / 4096), 0).r);
    vec3 w = texelFetch(prtDirections, ivec2(k, 0), 0).xyz;
    bk[i] = k;
    bcA[i] = (glossyParts(la, n, w, wo) * prtQuadrature).PRT_SWIZZLE;
#if PRT_LEVELS > 1
    bcB[i] = (lb >= 0 ? glossyParts(lb, n, w, wo) * prtQuadrature : vec4(0.0)).PRT_SWIZZLE;
#endif
  }
  gThetaO = atan(length(cross(n, wo)), cosO);
  gTo = wo - cosO * n;
  gSinO2 = dot(gTo, gTo);
  gN = n;
  gWo = wo;
  gCosO = cosO;
  gLa = la;
  gLb = lb;
  gWa = wa;
  gWb = wb;
  acc0 = vec3(0.0);
  acc1 = vec3(0.0);
  acc2 = vec3(0.0);
  acc3 = vec3(0.0);
  // for each chunk of lights: the per-light blocked sums over this vertex's blocked
  // directions, then each light's clamped glossy transfer (prt/chunks.ts writes this)
#pragma prt_light_chunks
  return acc0 * prtColour0 + acc1 * prtColour1 + acc2 * prtColour2 + acc3 * prtColour3;
}
#endif

// albedo / pi * D l, 4 lights a texel
vec3 diffuseRadiance(int id) {
  int x0 = (id % prtDLayout.y) * prtDLayout.x, y = id / prtDLayout.y;
  vec3 s = vec3(0.0);
  for (int t = 0; t < prtDLayout.x; t++) {
    vec4 d = texelFetch(prtD, ivec2(x0 + t, y), 0);
    s += vec3(dot(d, texelFetch(prtLights, ivec2(t, 2), 0)),
              dot(d, texelFetch(prtLights, ivec2(t, 3), 0)),
              dot(d, texelFetch(prtLights, ivec2(t, 4), 0)));
  }
  return s * prtAlbedo / 3.141592653589793;
}

// Outgoing radiance of scene vertex `id` at p with normal n towards `eye` (linear RGB).
vec3 prtRadiance(int id, vec3 p, vec3 n, vec3 eye) {
  vec3 radiance = diffuseRadiance(id);
#ifdef PRT_GLOSSY
  vec3 wo = eye - p;
  wo /= max(length(wo), 1e-12);
  float cosO = dot(wo, n);
  if (cosO > 0.0) radiance += glossyRadiance(n, wo, cosO);
#endif
  return radiance;
}
