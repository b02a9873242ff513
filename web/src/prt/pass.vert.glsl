// One point per vertex into its own texel of the radiance target: the engine's radiance.
#include <prt_radiance>

uniform ivec2 prtTarget; // width, height of the radiance target
flat out vec3 vRadiance;

void main() {
  int id = prtVertexOffset + gl_VertexID;
  vRadiance = prtRadiance(id, position, normal, cameraPosition);
  vec2 texel = (vec2(float(id % prtTarget.x), float(id / prtTarget.x)) + 0.5) / vec2(prtTarget);
  gl_Position = vec4(texel * 2.0 - 1.0, 0.0, 1.0);
  gl_PointSize = 1.0;
}
