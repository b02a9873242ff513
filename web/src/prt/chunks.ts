// Writes the glossy light loop of radiance.glsl unrolled over lights, in chunks.
//
// Each chunk keeps its lights' sums of the lobe's quadrature in plain variables, over the
// vertex's blocked directions (a, b: levels a and b) and over its seen directions above the
// horizon (s, t), reading the lobe values of four lights per texel, so the inner loops index
// no array by light (a software rasteriser such as SwiftShader gathers such reads lane by
// lane) and evaluate no exponential. A chunk of 16 lights keeps 32 vec4 sums (8 lights with
// two roughness levels), few enough for a GPU's registers.

/** GLSL for `#pragma prt_light_chunks`, for n lights; two roughness levels or one.
 * The lobe values G_j(w_k) come from prtLobes: texel (t, k) holds lights 4t .. 4t + 3. */
export function lightChunks(n: number, twoLevels: boolean): string {
  const chunk = twoLevels ? 8 : 16;
  const out: string[] = [];
  for (let j0 = 0; j0 < n; j0 += chunk) {
    const size = Math.min(chunk, n - j0);
    const texels = Math.ceil(size / 4);
    const js = Array.from({ length: size }, (_, i) => j0 + i);
    const zero = (p: string) => `    PRT_PART ${js.map((j) => `${p}${j} = PRT_PART(0.0)`).join(", ")};`;
    out.push("  {");
    out.push(zero("a"), zero("s"));
    if (twoLevels) out.push(zero("b"), zero("t"));
    // one walk over a list of directions (k, BRDF values) adding into sums pa (and pb)
    const walk = (length: string, ks: string, ca: string, cb: string, pa: string, pb: string) => {
      out.push(`    for (int i = 0; i < ${length}; i++) {`);
      out.push(`      int k = ${ks}[i];\n      PRT_PART ca = ${ca}[i];${twoLevels ? `\n      PRT_PART cb = ${cb}[i];` : ""}`);
      for (let t = 0; t < texels; t++) out.push(`      vec4 g${t} = texelFetch(prtLobes, ivec2(${j0 / 4 + t}, k), 0);`);
      js.forEach((j, q) => {
        const g = `g${q >> 2}.${"xyzw"[q & 3]}`;
        out.push(`      ${pa}${j} += ca * ${g};${twoLevels ? ` ${pb}${j} += cb * ${g};` : ""}`);
      });
      out.push("    }");
    };
    walk("count", "bk", "bcA", "bcB", "a", "b");
    walk("seen", "sk", "scA", "scB", "s", "t");
    // the lights themselves in a loop: inlining each one's table lookups would make the
    // shader too large to compile quickly
    out.push(`    vec4 ba[${size}], sa[${size}], bb[${size}], sb[${size}];`);
    js.forEach((j, q) => out.push(`    ba[${q}] = PRT_WIDEN(a${j}); sa[${q}] = PRT_WIDEN(s${j}); ` +
      (twoLevels ? `bb[${q}] = PRT_WIDEN(b${j}); sb[${q}] = PRT_WIDEN(t${j});` : `bb[${q}] = vec4(0.0); sb[${q}] = vec4(0.0);`)));
    out.push(`    for (int q = 0; q < ${size}; q++) shadeLight(${j0} + q, ba[q], sa[q], bb[q], sb[q]);`);
    out.push("  }");
  }
  return out.join("\n");
}

/** Defines for a material with `components` glossy components (1 to 4). */
export function partDefines(components: number): Record<string, string> {
  const c = Math.min(4, Math.max(1, components));
  const type = ["float", "vec2", "vec3", "vec4"][c - 1];
  const widen = ["vec4(x, 0.0, 0.0, 0.0)", "vec4(x, 0.0, 0.0)", "vec4(x, 0.0)", "(x)"][c - 1];
  return { PRT_PART: type, PRT_SWIZZLE: "xyzw".slice(0, c), "PRT_WIDEN(x)": widen };
}
