// Per-vertex PRT radiance, the engine's SceneTransfer.radiance (envpaint/transfer.py):
//
//   L_c(x, w_o) = albedo_c / pi  sum_j D[x, j] l_jc
//               + sum_p colour_pc sum_j l_jc B_p(w_o; n, xi_j) (1 - Qb_pj / (Qb_pj + Qs_pj))
//               + (4 pi / 2K) sum_{k blocked at x} (sum_p f_p(w_k, w_o) cos_k colour_pc) L_dc(hit_k)
//   Qb_pj, Qs_pj = (4 pi / 2K) sum_k G_j(w_k) f_p(w_k, w_o) cos_k over the blocked, resp.
//                  the seen directions above the horizon (the lobe's visible fraction)
//
// B comes from the engine's glossy table (trilinear, clamped, as map_coordinates(order=1,
// mode="nearest")), the sums from the precompute's Fibonacci directions and blocked bits.
// L_d(hit) is the diffuse radiance (albedo / pi D l, the diffuse pass's target) where the
// blocked ray met its triangle, by the hit's barycentrics (the glossy bounce, PRT_BOUNCE).
// With PRT_FIXED, the base HDRI's fixed layer (envpaint/viewport/fixed.py) times
// prtFixedWeight (0: hidden): its diffuse radiance, and per glossy component p
// colour_p a_p(n.w_o) (Btilde_p(r) v_p(x, w_o) narrow | I(B) / pi broad), v_p per channel
// the open share of f_p(w_k, w_o) cos_k P_k over the directions above the horizon, P_k B's
// power nearest direction k (prtFixedPower; without the peaks for a sampled component);
// a component that light-samples the layer's peaks adds colour_p sum_s (1 - blocked_s)
// f_p(d_s, w_o) cos P_s (fixedPeaks; its map then lacks them). The maps and peaks are of
// the base B itself, so the lobes' direct glossy light takes l - prtFixedWeight q (q the
// layer's lobe coefficients, prtLights row 5), and the diffuse pass the bounce reads holds
// albedo / pi D l + prtFixedWeight fixedDiffuse (the engine's FixedShading.radiance).
// With PRT_FINE, a refined design's fine lobes (envpaint/viewport/fine.py): prtFineDiffuse,
// and per fine lobe f above the horizon whose nearest precompute direction is not blocked
// sum_p colour_p m_fp sum_t w_t B^f_tp(w_o; n, a_f) l_f (B^f the fine table, prtFineGlossy;
// m_fp 1 near the mirror direction, else prtFineBroad where n.a_f > 0).
// Mirrored step by step by envpaint/viewport/shader_model.py. Defines: PRT_GLOSSY, PRT_FIXED,
// PRT_FINE, PRT_LEVELS, PRT_BRDF, PRT_MAX_BLOCKED, PRT_DIRECTIONS, PRT_BOUNCE, and PRT_PART /
// PRT_SWIZZLE / PRT_WIDEN: the type holding the material's C components.

precision highp float;
precision highp int;
precision highp sampler2D;
precision highp usampler2D;
precision highp sampler3D;

uniform sampler2D prtD;          // RGBA16F: D, 4 lights a texel, a vertex's texels in one row
uniform ivec2 prtDLayout;        // texels per vertex, vertices per row
uniform sampler2D prtLights;     // RGBA32F rows: 0 coefficients, 1 centres, 2-4 D-packed r, g, b,
                                 // 5 the fixed layer's lobe coefficients q
uniform int prtLightCount;
uniform int prtVertexOffset;     // this object's first vertex in the scene
in vec3 prtAlbedo;
#ifdef PRT_FIXED
in vec3 prtFixedDiffuse;         // the fixed layer's diffuse radiance
uniform float prtFixedWeight;    // 1 shown, 0 hidden
#endif
#ifdef PRT_FINE
in vec3 prtFineDiffuse;          // the fine lobes' diffuse radiance (zero without)
#endif

#ifdef PRT_GLOSSY
#include <prt_brdf>
uniform usampler2D prtBlocked;   // R32UI: blocked rays, face << prtBlockedBits | k, 4096 a row
uniform int prtBlockedBits;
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
#ifdef PRT_BOUNCE
uniform sampler2D prtPositions;  // RGBA32F: every scene vertex's position, 4096 a row
uniform usampler2D prtFaces;     // RGBA32UI: every triangle's corners, 4096 a row
uniform sampler2D prtDiffuseMap; // every vertex's diffuse radiance (the diffuse pass)
uniform int prtDiffuseWidth;
uniform float prtRayOffset;      // the precompute's ray origins: p + offset n

vec3 vertexPosition(uint v) { return texelFetch(prtPositions, ivec2(int(v % 4096u), int(v / 4096u)), 0).xyz; }
vec3 vertexDiffuse(uint v) {
  int w = prtDiffuseWidth;
  return texelFetch(prtDiffuseMap, ivec2(int(v) % w, int(v) / w), 0).rgb;
}

// The diffuse radiance where the ray o + t w meets triangle `face` (Moller-Trumbore
// barycentrics), zero on the triangle's back, as precompute/bounce.py's hit_corners.
vec3 hitRadiance(uint face, vec3 o, vec3 w) {
  uvec4 tri = texelFetch(prtFaces, ivec2(int(face % 4096u), int(face / 4096u)), 0);
  vec3 p0 = vertexPosition(tri.x);
  vec3 e1 = vertexPosition(tri.y) - p0, e2 = vertexPosition(tri.z) - p0;
  vec3 pv = cross(w, e2);
  float det = dot(e1, pv);
  if (det == 0.0 || dot(cross(e1, e2), w) >= 0.0) return vec3(0.0);
  vec3 tv = o - p0;
  float u = dot(tv, pv) / det, v = dot(w, cross(tv, e1)) / det;
  return (1.0 - u - v) * vertexDiffuse(tri.x) + u * vertexDiffuse(tri.y) + v * vertexDiffuse(tri.z);
}
#endif

#ifdef PRT_FIXED
in vec3 prtFixedIrradiance;      // I_x: a broad component's share is colour a_p I_x / pi
uniform sampler2D prtFixedMaps;  // RGBA16F: the distinct blurred maps, Mitsuba layout, stacked
uniform sampler2D prtFixedAlbedo; // RGBA32F (bins, 1): a_p at cos theta_o = (i + 0.5) / bins
uniform vec4 prtFixedMapY;       // per component: its map's first row, -1 broad
uniform sampler2D prtFixedPower; // RGBA32F (2K, 2): B's power nearest direction k, row 1 without the peaks
uniform vec2 prtFixedMapSize;    // width, height of one map

// Ftilde at direction r, bilinear as io/envmap.py sample_preset("mitsuba") (wraps in u)
vec3 fixedMap(float y0, vec3 r) {
  float w = prtFixedMapSize.x, h = prtFixedMapSize.y;
  float u = atan(r.x, -r.z) / (2.0 * PI);
  u -= floor(u);
  float t = atan(length(r.xz), r.y) / PI;
  float x = u * w - 0.5;
  x -= w * floor(x / w);
  float y = clamp(t * (h - 1.0), 0.0, h - 1.0);
  float fx0 = floor(x);
  int iw = int(w);
  int x0 = int(fx0) % iw, x1 = (x0 + 1) % iw;
  int yi = min(int(floor(y)), int(h) - 2);
  float fx = x - fx0, fy = y - float(yi);
  int row = int(y0) + yi;
  vec3 top = mix(texelFetch(prtFixedMaps, ivec2(x0, row), 0).rgb, texelFetch(prtFixedMaps, ivec2(x1, row), 0).rgb, fx);
  vec3 bottom = mix(texelFetch(prtFixedMaps, ivec2(x0, row + 1), 0).rgb, texelFetch(prtFixedMaps, ivec2(x1, row + 1), 0).rgb, fx);
  return mix(top, bottom, fy);
}

// per component the sums of f_p cos (4 pi / 2K) P_k over the open (gFO) and the blocked
// (gFH) directions above the horizon, filled by the glossy walks (fixedWeigh)
vec3 gFO0, gFO1, gFO2, gFO3, gFH0, gFH1, gFH2, gFH3;

// the open share per channel, 1 where no weight is left (base/shading.py visible_fraction)
vec3 fixedVisible(vec3 open, vec3 hidden) {
  vec3 total = open + hidden;
  vec3 v = clamp(open / max(total, vec3(1e-37)), 0.0, 1.0);
  return vec3(total.x > 1e-30 ? v.x : 1.0, total.y > 1e-30 ? v.y : 1.0, total.z > 1e-30 ? v.z : 1.0);
}

uniform int prtFixedLevel;       // the BRDF level the layer shades with
uniform vec4 prtFixedFiltered;   // 1 per component by filtered importance sampling (fixed.py)
uniform vec4 prtFixedFis;        // its GGX alpha, samples M, levels, footprint

// the level stack from row y0 at direction w, blended at fractional level lod
vec3 fixedLevels(float y0, vec3 w, float lod) {
  int levels = int(prtFixedFis.z);
  int lo = min(int(floor(lod)), levels - 2);
  float h = prtFixedMapSize.y;
  return mix(fixedMap(y0 + float(lo) * h, w), fixedMap(y0 + float(lo + 1) * h, w), lod - float(lo));
}

// the base-2 radical inverse of i (Hammersley's second coordinate)
float radicalInverse(uint b) {
  b = (b << 16u) | (b >> 16u);
  b = ((b & 0x55555555u) << 1u) | ((b & 0xAAAAAAAAu) >> 1u);
  b = ((b & 0x33333333u) << 2u) | ((b & 0xCCCCCCCCu) >> 2u);
  b = ((b & 0x0F0F0F0Fu) << 4u) | ((b & 0xF0F0F0F0u) >> 4u);
  b = ((b & 0x00FF00FFu) << 8u) | ((b & 0xFF00FF00u) >> 8u);
  return float(b) * 2.3283064365386963e-10;
}

// per filtered component (1 / M) sum_s f_p cos / pdf B_lod(w_s) over M Hammersley samples
// of GGX's visible normals (Heitz 2018), base/fis.py filtered; the frame x along wo's
// tangent part (tangent_frames' where wo is n)
vec3 gFF0, gFF1, gFF2, gFF3;
void fixedFiltered(vec3 n, vec3 wo, float cosO) {
  gFF0 = gFF1 = gFF2 = gFF3 = vec3(0.0);
  vec3 tx = wo - cosO * n;
  float tl = length(tx);
  if (tl > 1e-6) tx /= tl;
  else tx = normalize(cross(abs(n.y) < 0.9 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0), n));
  vec3 ty = cross(n, tx);
  vec3 woL = vec3(dot(wo, tx), dot(wo, ty), cosO);
  float alpha = prtFixedFis.x, a2 = alpha * alpha;
  int count = int(prtFixedFis.y);
  vec3 vh = normalize(vec3(alpha * woL.x, alpha * woL.y, woL.z));
  float lensq = vh.x * vh.x + vh.y * vh.y;
  vec3 t1 = lensq > 1e-12 ? vec3(-vh.y, vh.x, 0.0) / sqrt(lensq) : vec3(1.0, 0.0, 0.0);
  vec3 t2 = cross(vh, t1);
  float c = max(woL.z, 1e-9);
  float g1 = 2.0 * c / (c + sqrt(a2 + (1.0 - a2) * c * c));
  float texel = 2.0 * PI / prtFixedMapSize.x;
  float levels = prtFixedFis.z;
  for (int i = 0; i < count; i++) {
    float u1 = (float(i) + 0.5) / float(count), u2 = radicalInverse(uint(i));
    float r = sqrt(u1), phi = 2.0 * PI * u2;
    float p1 = r * cos(phi), p2 = r * sin(phi);
    float s = 0.5 * (1.0 + vh.z);
    p2 = (1.0 - s) * sqrt(max(1.0 - p1 * p1, 0.0)) + s * p2;
    vec3 nh = p1 * t1 + p2 * t2 + sqrt(max(1.0 - p1 * p1 - p2 * p2, 0.0)) * vh;
    vec3 hl = normalize(vec3(alpha * nh.x, alpha * nh.y, max(nh.z, 0.0)));
    vec3 wiL = 2.0 * dot(hl, woL) * hl - woL;
    if (wiL.z <= 0.0) continue;
    float ch = hl.z;
    float den = ch * ch * (a2 - 1.0) + 1.0;
    float pdf = g1 * a2 / (PI * den * den) / (4.0 * c);
    if (!(pdf > 0.0)) continue;
    vec3 w = wiL.x * tx + wiL.y * ty + wiL.z * n;
    vec4 f = glossyParts(prtFixedLevel, n, w, wo) * prtFixedFiltered / pdf;
    float x = prtFixedFis.w * sqrt(1.0 / (float(count) * pdf) / (2.0 * PI)) / texel;
    float lod = clamp(x < 1.0 ? x : 1.0 + log2(x), 0.0, levels - 1.0);
    vec3 l0 = prtFixedFiltered.x > 0.5 ? fixedLevels(prtFixedMapY.x, w, lod) : vec3(0.0);
    vec3 l1 = prtFixedFiltered.y > 0.5 ? (prtFixedMapY.y == prtFixedMapY.x ? l0 : fixedLevels(prtFixedMapY.y, w, lod)) : vec3(0.0);
    vec3 l2 = prtFixedFiltered.z > 0.5 ? (prtFixedMapY.z == prtFixedMapY.x ? l0 : fixedLevels(prtFixedMapY.z, w, lod)) : vec3(0.0);
    vec3 l3 = prtFixedFiltered.w > 0.5 ? (prtFixedMapY.w == prtFixedMapY.x ? l0 : fixedLevels(prtFixedMapY.w, w, lod)) : vec3(0.0);
    gFF0 += f.x * l0;
    gFF1 += f.y * l1;
    gFF2 += f.z * l2;
    gFF3 += f.w * l3;
  }
  float inv = 1.0 / float(count);
  gFF0 *= inv; gFF1 *= inv; gFF2 *= inv; gFF3 *= inv;
}

// the fixed layer's glossy radiance towards wo (r its mirror direction)
vec3 fixedGlossy(vec3 n, vec3 wo, float cosO) {
  vec3 r = 2.0 * cosO * n - wo;
  int bins = textureSize(prtFixedAlbedo, 0).x;
  float xa = clamp(cosO * float(bins) - 0.5, 0.0, float(bins - 1));
  int i0 = min(int(floor(xa)), bins - 2);
  vec4 a = mix(texelFetch(prtFixedAlbedo, ivec2(i0, 0), 0), texelFetch(prtFixedAlbedo, ivec2(i0 + 1, 0), 0), xa - float(i0));
  vec3 broad = prtFixedIrradiance / PI;
  vec3 s0 = prtFixedMapY.x >= 0.0 ? fixedMap(prtFixedMapY.x, r) * fixedVisible(gFO0, gFH0) : broad;
  vec3 s1 = prtFixedMapY.y >= 0.0 ? fixedMap(prtFixedMapY.y, r) * fixedVisible(gFO1, gFH1) : broad;
  vec3 s2 = prtFixedMapY.z >= 0.0 ? fixedMap(prtFixedMapY.z, r) * fixedVisible(gFO2, gFH2) : broad;
  vec3 s3 = prtFixedMapY.w >= 0.0 ? fixedMap(prtFixedMapY.w, r) * fixedVisible(gFO3, gFH3) : broad;
  if (prtFixedFis.y > 0.0) {
    // a filtered component: its integral replaces a_p Btilde_p(r)
    fixedFiltered(n, wo, cosO);
    if (prtFixedFiltered.x > 0.5) { a.x = 1.0; s0 = gFF0 * fixedVisible(gFO0, gFH0); }
    if (prtFixedFiltered.y > 0.5) { a.y = 1.0; s1 = gFF1 * fixedVisible(gFO1, gFH1); }
    if (prtFixedFiltered.z > 0.5) { a.z = 1.0; s2 = gFF2 * fixedVisible(gFO2, gFH2); }
    if (prtFixedFiltered.w > 0.5) { a.w = 1.0; s3 = gFF3 * fixedVisible(gFO3, gFH3); }
  }
  return a.x * prtColour0 * s0 + a.y * prtColour1 * s1 + a.z * prtColour2 * s2 + a.w * prtColour3 * s3;
}

uniform sampler2D prtFixedPeaks;       // RGBA32F (P, 2): row 0 directions d_s, row 1 power P_s
uniform usampler2D prtFixedPeakBlocked; // R32UI: per vertex prtFixedPeakWords words, 4096 a row
uniform int prtFixedPeakCount;         // P; 0 when no component samples the peaks
uniform int prtFixedPeakWords;
uniform vec4 prtFixedSampled;          // 1 per sampled component

// f_p cos (4 pi / 2K) at the layer's level: the walk's own values `c` with one level
vec4 fixedParts(vec4 c, vec3 n, vec3 w, vec3 wo) {
#if PRT_LEVELS > 1
  return glossyParts(prtFixedLevel, n, w, wo) * prtQuadrature;
#else
  return c;
#endif
}

// direction k, above the horizon, into the open or the blocked sums: f_p times B's power
void fixedWeigh(int k, vec4 f, bool hidden) {
  vec3 p0 = texelFetch(prtFixedPower, ivec2(k, 0), 0).rgb;
  vec3 p1 = texelFetch(prtFixedPower, ivec2(k, 1), 0).rgb;
  vec3 w0 = f.x * (prtFixedSampled.x > 0.5 ? p1 : p0);
  vec3 w1 = f.y * (prtFixedSampled.y > 0.5 ? p1 : p0);
  vec3 w2 = f.z * (prtFixedSampled.z > 0.5 ? p1 : p0);
  vec3 w3 = f.w * (prtFixedSampled.w > 0.5 ? p1 : p0);
  if (hidden) { gFH0 += w0; gFH1 += w1; gFH2 += w2; gFH3 += w3; }
  else { gFO0 += w0; gFO1 += w1; gFO2 += w2; gFO3 += w3; }
}

// the sampled components' light from the peaks the vertex's rays did not find blocked:
// sum_p colour_p sum_s (1 - bit_s) f_p(d_s, w_o) cos P_s
vec3 fixedPeaks(int id, vec3 n, vec3 wo) {
  vec3 q0 = vec3(0.0), q1 = vec3(0.0), q2 = vec3(0.0), q3 = vec3(0.0);
  uint bits = 0u;
  for (int s = 0; s < prtFixedPeakCount; s++) {
    if ((s & 31) == 0) {
      int e = id * prtFixedPeakWords + (s >> 5);
      bits = texelFetch(prtFixedPeakBlocked, ivec2(e % 4096, e / 4096), 0).r;
    }
    if ((bits & (1u << uint(s & 31))) != 0u) continue;
    vec3 d = texelFetch(prtFixedPeaks, ivec2(s, 0), 0).xyz;
    if (dot(n, d) <= 0.0) continue;
    vec4 f = glossyParts(prtFixedLevel, n, d, wo) * prtFixedSampled;
    vec3 power = texelFetch(prtFixedPeaks, ivec2(s, 1), 0).rgb;
    q0 += f.x * power;
    q1 += f.y * power;
    q2 += f.z * power;
    q3 += f.w * power;
  }
  return q0 * prtColour0 + q1 * prtColour1 + q2 * prtColour2 + q3 * prtColour3;
}
#endif

// a glossy table (shape n_o, n_xi, n_phi, theta_max; its first slice z) at angles theta_o,
// theta_xi, dphi: trilinear between texel centres, clamped, as map_coordinates(order=1,
// mode="nearest")
vec4 tableLookup(sampler3D table, vec4 s, int z, float thetaO, float thetaXi, float dphi) {
  vec3 c = vec3(dphi * ((s.z - 1.0) / PI), thetaXi * ((s.y - 1.0) / s.w), thetaO * ((s.x - 1.0) / (0.5 * PI)));
  c = clamp(c, vec3(0.0), s.zyx - 1.0);
  vec3 lo = floor(c);
  vec3 t = c - lo;
  ivec3 i0 = ivec3(lo);
  ivec3 i1 = min(i0 + 1, ivec3(s.zyx) - 1);
  int z0 = i0.z + z, z1 = i1.z + z;
  vec4 a = mix(mix(texelFetch(table, ivec3(i0.x, i0.y, z0), 0), texelFetch(table, ivec3(i1.x, i0.y, z0), 0), t.x),
               mix(texelFetch(table, ivec3(i0.x, i1.y, z0), 0), texelFetch(table, ivec3(i1.x, i1.y, z0), 0), t.x), t.y);
  vec4 b = mix(mix(texelFetch(table, ivec3(i0.x, i0.y, z1), 0), texelFetch(table, ivec3(i1.x, i0.y, z1), 0), t.x),
               mix(texelFetch(table, ivec3(i0.x, i1.y, z1), 0), texelFetch(table, ivec3(i1.x, i1.y, z1), 0), t.x), t.y);
  return mix(a, b, t.z);
}

// B (one value per component) of level `level`
vec4 unoccluded(int level, float thetaO, float thetaXi, float dphi) {
  return tableLookup(prtGlossy, prtLevelShape[level], prtLevelZ[level], thetaO, thetaXi, dphi);
}

#ifdef PRT_FINE
uniform sampler2D prtFine;       // RGBA32F (e, 2): row 0 axis a_f, its nearest direction k in w; row 1 l_f
uniform int prtFineCount;        // 0: no fine lobes
uniform float prtFineHorizon;
uniform sampler3D prtFineGlossy; // RGBA32F atlas of the levels' fine B tables
uniform vec4 prtFineLevelShape[PRT_LEVELS];
uniform int prtFineLevelZ[PRT_LEVELS];
uniform float prtFineReachCos;   // a_f this near the mirror direction: every component
uniform vec4 prtFineBroad;       // elsewhere: 1 per broad component

// the fine B of level `level`
vec4 fineUnoccluded(int level, float thetaO, float thetaXi, float dphi) {
  return tableLookup(prtFineGlossy, prtFineLevelShape[level], prtFineLevelZ[level], thetaO, thetaXi, dphi);
}
#endif

// per-vertex state shared by the generated light chunks
vec3 gN, gWo, gTo, gP;
float gCosO, gThetaO, gSinO2, gWa, gWb;
int gLa, gLb;
vec3 acc0, acc1, acc2, acc3;

// one minus the blocked part of the lobe's quadrature, per component (1 where it is zero)
vec4 visibleFraction(vec4 blocked, vec4 seen) {
  vec4 total = blocked + seen;
  vec4 f = clamp(1.0 - blocked / max(total, vec4(1e-37)), 0.0, 1.0);
  return mix(vec4(1.0), f, vec4(greaterThan(total, vec4(0.0))));
}

// light j with the lobe's sums over the blocked (bl) and the seen (se) directions, levels
// a and b: add l_j B (1 - Qb / (Qb + Qs)), l_j less the fixed layer's q_j when it is shown
void shadeLight(int j, vec4 blA, vec4 seA, vec4 blB, vec4 seB) {
  vec3 l = texelFetch(prtLights, ivec2(j, 0), 0).rgb;
#ifdef PRT_FIXED
  l -= prtFixedWeight * texelFetch(prtLights, ivec2(j, 5), 0).rgb;
#endif
  vec3 xi = texelFetch(prtLights, ivec2(j, 1), 0).xyz;
  // the engine's angles, via atan2 of (|cross|, dot): acos loses ~1e-4 rad near 0 in float32
  float cosXi = dot(gN, xi);
  float thetaXi = atan(length(cross(gN, xi)), cosXi);
  vec3 tXi = xi - cosXi * gN;
  float sin2 = gSinO2 * dot(tXi, tXi);
  float dphi = sin2 > 1e-18 ? atan(length(cross(gTo, tXi)), dot(gTo, tXi)) : 0.0;
  vec4 g = gWa * unoccluded(gLa, gThetaO, thetaXi, dphi) * visibleFraction(blA, seA);
#if PRT_LEVELS > 1
  if (gLb >= 0) g += gWb * unoccluded(gLb, gThetaO, thetaXi, dphi) * visibleFraction(blB, seB);
#endif
  acc0 += g.x * l;
  acc1 += g.y * l;
  acc2 += g.z * l;
  acc3 += g.w * l;
}

vec3 glossyRadiance(vec3 p, vec3 n, vec3 wo, float cosO) {
  gP = p;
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
  // the vertex's blocked directions and the BRDF there, times the quadrature weight; with
  // PRT_BOUNCE the diffuse light the blocked rays bring back
  int bk[PRT_MAX_BLOCKED];
  PRT_PART bcA[PRT_MAX_BLOCKED]; // only the material's components: float to vec4
#if PRT_LEVELS > 1
  PRT_PART bcB[PRT_MAX_BLOCKED];
#endif
  vec3 bounce = vec3(0.0);
#ifdef PRT_FIXED
  bool fixedOn = prtFixedWeight > 0.0;
  gFO0 = gFO1 = gFO2 = gFO3 = gFH0 = gFH1 = gFH2 = gFH3 = vec3(0.0);
#endif
  int start = int(prtBlockRange.x);
  int count = min(int(prtBlockRange.y), PRT_MAX_BLOCKED);
  uint mask = (1u << uint(prtBlockedBits)) - 1u;
  for (int i = 0; i < count; i++) {
    int e = start + i;
    uint entry = texelFetch(prtBlocked, ivec2(e % 4096, e / 4096), 0).r;
    int k = int(entry & mask);
    vec3 w = texelFetch(prtDirections, ivec2(k, 0), 0).xyz;
    bk[i] = k;
    vec4 ca = glossyParts(la, n, w, wo) * prtQuadrature;
    bcA[i] = ca.PRT_SWIZZLE;
#ifdef PRT_FIXED
    if (fixedOn && dot(n, w) > 0.0) fixedWeigh(k, fixedParts(ca, n, w, wo), true);
#endif
    vec4 lit = wa * ca;
#if PRT_LEVELS > 1
    vec4 cb = lb >= 0 ? glossyParts(lb, n, w, wo) * prtQuadrature : vec4(0.0);
    bcB[i] = cb.PRT_SWIZZLE;
    lit += wb * cb;
#endif
#ifdef PRT_BOUNCE
    vec3 f = lit.x * prtColour0 + lit.y * prtColour1 + lit.z * prtColour2 + lit.w * prtColour3;
    if (f != vec3(0.0)) bounce += f * hitRadiance(entry >> uint(prtBlockedBits), gP + prtRayOffset * n, w);
#endif
  }
  // the seen directions above the horizon: every direction but the blocked ones (ascending)
  int sk[PRT_DIRECTIONS];
  PRT_PART scA[PRT_DIRECTIONS];
#if PRT_LEVELS > 1
  PRT_PART scB[PRT_DIRECTIONS];
#endif
  int seen = 0, next = 0;
  for (int k = 0; k < PRT_DIRECTIONS; k++) {
    if (next < count && bk[next] == k) { next++; continue; }
    vec3 w = texelFetch(prtDirections, ivec2(k, 0), 0).xyz;
    if (dot(n, w) <= 0.0) continue;
    sk[seen] = k;
    vec4 cs = glossyParts(la, n, w, wo) * prtQuadrature;
    scA[seen] = cs.PRT_SWIZZLE;
#ifdef PRT_FIXED
    if (fixedOn) fixedWeigh(k, fixedParts(cs, n, w, wo), false);
#endif
#if PRT_LEVELS > 1
    scB[seen] = (lb >= 0 ? glossyParts(lb, n, w, wo) * prtQuadrature : vec4(0.0)).PRT_SWIZZLE;
#endif
    seen++;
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
  // for each chunk of lights: the lobe's sums over the blocked and the seen directions,
  // then each light's glossy transfer (prt/chunks.ts writes this)
#pragma prt_light_chunks
  vec3 result = acc0 * prtColour0 + acc1 * prtColour1 + acc2 * prtColour2 + acc3 * prtColour3 + bounce;
#ifdef PRT_FINE
  // the fine lobes: V_f the blocked bit of a_f's nearest direction (bk ascending)
  vec3 mirror = 2.0 * cosO * n - wo;
  for (int f = 0; f < prtFineCount; f++) {
    vec4 ak = texelFetch(prtFine, ivec2(f, 0), 0);
    float cosXi = dot(n, ak.xyz);
    if (cosXi <= prtFineHorizon) continue;
    vec4 m = dot(mirror, ak.xyz) > prtFineReachCos ? vec4(1.0) : (cosXi > 0.0 ? prtFineBroad : vec4(0.0));
    if (m == vec4(0.0)) continue;
    int k = int(ak.w), lo = 0, hi = count;
    while (lo < hi) {
      int mid = (lo + hi) >> 1;
      if (bk[mid] < k) lo = mid + 1; else hi = mid;
    }
    if (lo < count && bk[lo] == k) continue;
    float thetaXi = atan(length(cross(n, ak.xyz)), cosXi);
    vec3 tXi = ak.xyz - cosXi * n;
    float dphi = gSinO2 * dot(tXi, tXi) > 1e-18 ? atan(length(cross(gTo, tXi)), dot(gTo, tXi)) : 0.0;
    vec4 b = vec4(0.0);
    for (int i = 0; i < PRT_LEVELS; i++) {
      float w = prtLevelWeights[i];
      if (w != 0.0) b += w * fineUnoccluded(i, gThetaO, thetaXi, dphi);
    }
    b *= m;
    vec3 l = texelFetch(prtFine, ivec2(f, 1), 0).rgb;
    result += (b.x * prtColour0 + b.y * prtColour1 + b.z * prtColour2 + b.w * prtColour3) * l;
  }
#endif
#ifdef PRT_FIXED
  if (fixedOn) result += prtFixedWeight * fixedGlossy(n, wo, cosO);
#endif
  return result;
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
  if (cosO > 0.0) {
    radiance += glossyRadiance(p, n, wo, cosO);
#ifdef PRT_FIXED
    if (prtFixedWeight > 0.0 && prtFixedPeakCount > 0) radiance += prtFixedWeight * fixedPeaks(id, n, wo);
#endif
  }
#endif
#ifdef PRT_FIXED
  radiance += prtFixedWeight * prtFixedDiffuse;
#endif
#ifdef PRT_FINE
  radiance += prtFineDiffuse;
#endif
  return radiance;
}
