layout(location = 0) out highp vec4 pc_fragColor;
#define gl_FragColor pc_fragColor
flat in vec3 vRadiance;

void main() {
  gl_FragColor = vec4(vRadiance, 1.0);
}
