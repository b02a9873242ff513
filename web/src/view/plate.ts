// Plate mode's geometry: the canvas rect at the plate's aspect inside the view, and the
// mapping from a client position to a plate pixel.

export interface Rect {
  left: number;
  top: number;
  width: number;
  height: number;
}

/** The largest rect of aspect plateW / plateH inside a viewW x viewH area, centred, in whole
 * CSS pixels (the bars take the rest). */
export function fitPlate(viewW: number, viewH: number, plateW: number, plateH: number): Rect {
  const aspect = plateW / plateH;
  let width = viewW, height = viewW / aspect;
  if (height > viewH) { height = viewH; width = viewH * aspect; }
  width = Math.max(1, Math.min(viewW, Math.round(width)));
  height = Math.max(1, Math.min(viewH, Math.round(height)));
  return { left: Math.floor((viewW - width) / 2), top: Math.floor((viewH - height) / 2), width, height };
}

/** The plate pixel (column, row from the top; pixel i is centred at i, the plate's true size)
 * under a client position over `canvas` (its client rect), or null outside it. */
export function platePixel(clientX: number, clientY: number, canvas: Rect, plateW: number, plateH: number): { x: number; y: number } | null {
  const fx = (clientX - canvas.left) / canvas.width;
  const fy = (clientY - canvas.top) / canvas.height;
  if (!(fx >= 0 && fx <= 1 && fy >= 0 && fy <= 1)) return null;
  const clamp = (v: number, n: number) => Math.min(n - 0.5, Math.max(-0.5, v));
  return { x: clamp(fx * plateW - 0.5, plateW), y: clamp(fy * plateH - 0.5, plateH) };
}
