// The mesh reads its vertices' radiance from the target the PRT pass filled (linear RGB).
precision highp sampler2D;

uniform sampler2D prtRadianceMap;
uniform int prtTargetWidth;
uniform int prtVertexOffset;
out vec3 vRadiance;

#ifdef PRT_GROUND
// The shadow catcher (envpaint/composite/render.py): a vertex the object shadows nowhere has
// its radiance with the object set to the one without it (shadow.py), so the ratio there is 1.
in float prtShadowed;          // 1 where the object blocks some direction of the vertex
uniform vec3 prtWithout;       // the ground's radiance alone: albedo / pi * (row . L)
uniform int prtPlateMode;      // 2: the shadow catcher (mesh.frag.glsl)
out float vShadowed;
out vec2 vGroundXZ;            // world x, z: the view's fade to the backdrop (mesh.frag.glsl)
#endif

void main() {
  int id = prtVertexOffset + gl_VertexID;
  vRadiance = texelFetch(prtRadianceMap, ivec2(id % prtTargetWidth, id / prtTargetWidth), 0).rgb;
#ifdef PRT_GROUND
  vShadowed = prtShadowed;
  vGroundXZ = (modelMatrix * vec4(position, 1.0)).xz;
  if (prtPlateMode == 2 && prtShadowed <= 0.0) vRadiance = prtWithout;
#endif
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}
