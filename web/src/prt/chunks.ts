// Writes the glossy light loop of radiance.glsl unrolled over lights, in chunks.
//
// Each chunk keeps its lights' blocked sums in plain variables and walks the vertex's
// blocked directions once, reading the lobe values of four lights per texel, so the inner
// loop indexes no array by light (a software rasteriser such as SwiftShader gathers such
// reads lane by lane) and evaluates no exponential. A chunk of 16 lights keeps 16 (or 32, with two roughness levels) vec4 sums,
// few enough for a GPU's registers.

const CHUNK = 16;

/** GLSL for `#pragma prt_light_chunks`, for n lights; two roughness levels or one.
 * The lobe values G_j(w_k) come from prtLobes: texel (t, k) holds lights 4t .. 4t + 3. */
export function lightChunks(n: number, twoLevels: boolean): string {
  const out: string[] = [];
  for (let j0 = 0; j0 < n; j0 += CHUNK) {
    const size = Math.min(CHUNK, n - j0);
    const texels = Math.ceil(size / 4);
    const js = Array.from({ length: size }, (_, i) => j0 + i);
    out.push("  {");
    out.push(`    PRT_PART ${js.map((j) => `a${j} = PRT_PART(0.0)`).join(", ")};`);
    if (twoLevels) out.push(`    PRT_PART ${js.map((j) => `b${j} = PRT_PART(0.0)`).join(", ")};`);
    out.push("    for (int i = 0; i < count; i++) {");
    out.push(`      int k = bk[i];\n      PRT_PART ca = bcA[i];${twoLevels ? "\n      PRT_PART cb = bcB[i];" : ""}`);
    for (let t = 0; t < texels; t++) {
      out.push(`      vec4 g${t} = texelFetch(prtLobes, ivec2(${j0 / 4 + t}, k), 0);`);
    }
    js.forEach((j, q) => {
      const g = `g${q >> 2}.${"xyzw"[q & 3]}`;
      out.push(`      a${j} += ca * ${g};${twoLevels ? ` b${j} += cb * ${g};` : ""}`);
    });
    out.push("    }");
    // the lights themselves in a loop: inlining each one's table lookups would make the
    // shader too large to compile quickly
    out.push(`    vec4 sa[${size}], sb[${size}];`);
    js.forEach((j, q) => out.push(`    sa[${q}] = PRT_WIDEN(a${j}); sb[${q}] = ${twoLevels ? `PRT_WIDEN(b${j})` : "vec4(0.0)"};`));
    out.push(`    for (int q = 0; q < ${size}; q++) shadeLight(${j0} + q, sa[q], sb[q]);`);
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
