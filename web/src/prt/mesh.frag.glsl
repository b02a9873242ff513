// Display: radiance * 2^stops, then the renderer's output encoding (sRGB on the canvas).
// On the ground while the plate is shown: the plate at this pixel, times with / without
// (clamped to [0, 1]) where a corner of the triangle is shadowed (prtPlateMode 2), else the
// plate itself (1, or 2 with no shadow here): background.ts draws the same plate texel.
// Otherwise the ground fades into the backdrop towards its edge (view/groundFade.ts).
layout(location = 0) out highp vec4 pc_fragColor;
#define gl_FragColor pc_fragColor
in vec3 vRadiance;
uniform float prtExposure;
#ifdef PRT_GROUND
precision highp sampler2D;
in float vShadowed;
uniform int prtPlateMode;      // 0 shade the ground, 1 the plate only, 2 the shadow catcher
uniform sampler2D prtPlate;    // the plate, sRGB decoded to linear; row 0 at the top
uniform vec4 prtViewport;      // the drawing viewport, device pixels: x, y, width, height
uniform vec3 prtWithout;
in vec2 vGroundXZ;
uniform vec4 prtFade;          // centre x, z; opaque out to z, transparent at w (world units)
#endif

void main() {
  float alpha = 1.0;
  vec3 c = max(vRadiance, 0.0);
#ifdef PRT_GROUND
  if (prtPlateMode > 0) {
    vec2 uv = (gl_FragCoord.xy - prtViewport.xy) / prtViewport.zw;
    c = texture(prtPlate, vec2(uv.x, 1.0 - uv.y)).rgb;
    if (prtPlateMode == 2 && vShadowed > 0.0) {
      // shadow_ratio: with / without in [0, 1], 1 where the ground receives no light
      vec3 ratio = vec3(1.0);
      for (int k = 0; k < 3; k++) if (prtWithout[k] > 0.0) ratio[k] = clamp(vRadiance[k] / prtWithout[k], 0.0, 1.0);
      c *= ratio;
    }
  } else if (prtFade.w > prtFade.z) {
    alpha = 1.0 - smoothstep(prtFade.z, prtFade.w, length(vGroundXZ - prtFade.xy));
  }
#endif
  gl_FragColor = vec4(c * prtExposure, alpha);
  #include <colorspace_fragment>
}
