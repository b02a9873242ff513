// Colour conversions. Inside envpaint every colour is linear Rec. 709 RGB (docs/conventions.md);
// sRGB (IEC 61966-2-1) is only for what the user sees and types (hex inputs, swatches, PNGs).

export type RGB = [number, number, number];

/** One sRGB-encoded channel in [0, 1] to linear. */
export function srgbToLinear(c: number): number {
  return c <= 0.04045 ? c / 12.92 : Math.pow((c + 0.055) / 1.055, 2.4);
}

/** One linear channel to sRGB encoding; clamps to [0, 1] first. */
export function linearToSrgb(c: number): number {
  const x = Math.min(1, Math.max(0, c));
  if (x >= 1) return 1;
  return x <= 0.0031308 ? x * 12.92 : 1.055 * Math.pow(x, 1 / 2.4) - 0.055;
}

/** "#rrggbb" (or "rrggbb", or "#rgb") to sRGB-encoded channels in [0, 1]. */
export function hexToSrgb(hex: string): RGB {
  let h = hex.trim().replace(/^#/, "");
  if (/^[0-9a-fA-F]{3}$/.test(h)) h = h.split("").map((ch) => ch + ch).join("");
  if (!/^[0-9a-fA-F]{6}$/.test(h)) throw new Error(`not a colour: "${hex}" (expected #rrggbb)`);
  return [0, 2, 4].map((k) => parseInt(h.slice(k, k + 2), 16) / 255) as RGB;
}

/** sRGB-encoded channels in [0, 1] to "#rrggbb" (clamped, rounded). */
export function srgbToHex(rgb: RGB): string {
  return "#" + rgb.map((c) => Math.round(Math.min(1, Math.max(0, c)) * 255).toString(16).padStart(2, "0")).join("");
}

export function hexToLinear(hex: string): RGB {
  return hexToSrgb(hex).map(srgbToLinear) as RGB;
}

/** Linear RGB in [0, 1] to "#rrggbb" (values above 1 clip). */
export function linearToHex(rgb: RGB): string {
  return srgbToHex(rgb.map(linearToSrgb) as RGB);
}

/** The brush colour: linear(hex) times the HDR intensity. */
export function colourWithIntensity(hex: string, intensity: number): RGB {
  if (!(intensity >= 0) || !Number.isFinite(intensity)) throw new Error(`intensity must be a finite number >= 0 (got ${intensity})`);
  return hexToLinear(hex).map((c) => c * intensity) as RGB;
}

/**
 * Splits a linear HDR colour into a displayable hex and an intensity >= 1 such that
 * hexToLinear(hex) * intensity reproduces it (up to 8-bit rounding of the hex).
 * Colours whose brightest channel is <= 1 get intensity 1.
 */
export function splitHdr(rgb: RGB): { hex: string; intensity: number } {
  const peak = Math.max(rgb[0], rgb[1], rgb[2]);
  const intensity = peak > 1 ? peak : 1;
  return { hex: linearToHex(rgb.map((c) => Math.max(0, c) / intensity) as RGB), intensity };
}

/** Linear radiance to an 8-bit sRGB display value after exposure (stops), as save_image does. */
export function toDisplay8(linear: number, exposure: number): number {
  return Math.round(linearToSrgb(linear * Math.pow(2, exposure)) * 255);
}

/** CSS colour for a linear HDR value, normalised so the brightest channel is at most 1. */
export function cssColour(rgb: RGB): string {
  return splitHdr(rgb).hex;
}
