// How well a stroke is met, for its row in the stroke list: the percentage reached and,
// for a missed stroke, why (the strokes pulling it off by name, the physical limits, the
// advice), from the state's attainment (envpaint/attainment.py).

import type { StrokeAttainment, StrokeState } from "../protocol.gen";

/** Percentage of its colour a stroke reaches: 100 (1 - relative miss), at least 0. */
export function reachedPercent(a: StrokeAttainment): number | null {
  return a.miss === null ? null : Math.max(0, Math.round(100 * (1 - a.miss)));
}

/** The short text next to the swatches: "97 %", or why there is no number. */
export function reachedLabel(s: StrokeState): string {
  const a = s.attainment;
  if (a.status === "orphaned") return "off the mesh";
  if (a.status === "hidden") return "hidden";
  if (a.status === "empty") return "no vertex";
  return `${reachedPercent(a)} %`;
}

/** Replaces stroke ids in an engine text by the strokes' names. */
export function withNames(text: string, names: Map<string, string>): string {
  let out = text;
  for (const [id, name] of names) out = out.replace(new RegExp(`(^|[^\\w-])${escape(id)}(?![\\w-])`, "g"), `$1${name}`);
  return out;
}

function escape(s: string): string {
  return s.replace(/[.*+?^${}()|[\]\\]/g, "\\$&");
}

/** The reasons of a missed stroke, one line each (empty when it is met). */
export function reasons(s: StrokeState, names: Map<string, string>): string[] {
  const a = s.attainment;
  if (a.status === "orphaned") return ["A mesh change left this stroke off the surface: it is not solved. Move it onto the model (M) or remove it."];
  if (a.status !== "missed") return [];
  const lines: string[] = [];
  const pulled = a.conflicts.map((c) => (c.stroke === null ? "the prior" : names.get(c.stroke) ?? c.stroke));
  if (pulled.length) lines.push(`Pulled off by ${pulled.join(", ")}.`);
  for (const lim of a.limits) lines.push(withNames(lim.text, names));
  for (const advice of a.advice) lines.push(`Try: ${withNames(advice, names)}.`);
  return lines;
}
