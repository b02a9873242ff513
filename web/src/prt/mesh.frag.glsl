// Display: radiance * 2^stops, then the renderer's output encoding (sRGB on the canvas).
layout(location = 0) out highp vec4 pc_fragColor;
#define gl_FragColor pc_fragColor
in vec3 vRadiance;
uniform float prtExposure;

void main() {
  gl_FragColor = vec4(max(vRadiance, 0.0) * prtExposure, 1.0);
  #include <colorspace_fragment>
}
