// The mesh reads its vertices' radiance from the target the PRT pass filled (linear RGB).
precision highp sampler2D;

uniform sampler2D prtRadianceMap;
uniform int prtTargetWidth;
uniform int prtVertexOffset;
out vec3 vRadiance;

void main() {
  int id = prtVertexOffset + gl_VertexID;
  vRadiance = texelFetch(prtRadianceMap, ivec2(id % prtTargetWidth, id / prtTargetWidth), 0).rgb;
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}
