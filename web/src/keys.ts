// Keyboard shortcuts: one table drives both the key handling and the help overlay.

export type ToolId = "diffuse" | "specular" | "eyedropper" | "rotate" | "orbit" | "move" | "light";

export type Command =
  | { kind: "tool"; tool: ToolId }
  | { kind: "radius"; factor: number }
  | { kind: "exposure"; delta: number }
  | { kind: "undo" }
  | { kind: "redo" }
  | { kind: "help" }
  | { kind: "escape" }
  | { kind: "deleteStroke" }
  | { kind: "toggleHidden" }
  | { kind: "resetView" }
  | { kind: "frame" }
  | { kind: "keepVersion" };

export interface KeyLike {
  key: string;
  ctrlKey: boolean;
  metaKey: boolean;
  shiftKey: boolean;
  altKey: boolean;
}

/** Shortcuts as the help overlay lists them. */
export const SHORTCUTS: { keys: string[]; label: string; group: string }[] = [
  { group: "Tools", keys: ["B"], label: "Diffuse brush" },
  { group: "Tools", keys: ["S"], label: "Specular brush" },
  { group: "Tools", keys: ["I"], label: "Eyedropper (view or reference image)" },
  { group: "Tools", keys: ["R"], label: "Rotate lighting (drag a highlight or shadow)" },
  { group: "Tools", keys: ["O"], label: "Orbit" },
  { group: "Tools", keys: ["M"], label: "Move the selected stroke" },
  { group: "Tools", keys: ["L"], label: "Place a light (Reflection, Illumination or Rim); Shift+click moves the selected one" },
  { group: "Brush", keys: ["["], label: "Smaller brush" },
  { group: "Brush", keys: ["]"], label: "Larger brush" },
  { group: "View", keys: ["Left drag"], label: "Paint / use tool (orbit with the orbit tool)" },
  { group: "View", keys: ["Right drag"], label: "Orbit" },
  { group: "View", keys: ["Middle drag"], label: "Pan" },
  { group: "View", keys: ["Wheel"], label: "Zoom" },
  { group: "View", keys: ["-", "="], label: "Exposure down / up half a stop" },
  { group: "View", keys: ["Home"], label: "Back to the project's saved view" },
  { group: "View", keys: ["F"], label: "Frame the object" },
  { group: "Edit", keys: ["Ctrl+Z"], label: "Undo" },
  { group: "Edit", keys: ["Ctrl+Shift+Z", "Ctrl+Y"], label: "Redo" },
  { group: "Edit", keys: ["Delete"], label: "Delete the selected stroke or light" },
  { group: "Edit", keys: ["H"], label: "Hide / show the selected stroke or light" },
  { group: "Edit", keys: ["Ctrl+S"], label: "Keep a version (see Versions)" },
  { group: "Help", keys: ["?", "F1"], label: "This help" },
  { group: "Help", keys: ["Esc"], label: "Close help, deselect" },
];

const TOOL_KEYS: Record<string, ToolId> = { b: "diffuse", s: "specular", i: "eyedropper", r: "rotate", o: "orbit", m: "move", l: "light" };

/**
 * The command for a key press, or null. `editable` is true while a text field has focus:
 * then no key is taken (the field keeps its own typing and its own undo).
 */
export function commandFor(e: KeyLike, editable: boolean): Command | null {
  const mod = e.ctrlKey || e.metaKey;
  const key = e.key.length === 1 ? e.key.toLowerCase() : e.key;
  // Ctrl+S (Cmd+S) everywhere, in a text field too: never the browser's "Save page"
  if (mod && !e.altKey && !e.shiftKey && key === "s") return { kind: "keepVersion" };
  if (editable) return null;
  if (mod && !e.altKey) {
    if (key === "z") return e.shiftKey ? { kind: "redo" } : { kind: "undo" };
    if (key === "y" && !e.shiftKey) return { kind: "redo" };
    return null;
  }
  if (e.altKey || e.metaKey || e.ctrlKey) return null;
  if (e.key === "F1" || e.key === "?") return { kind: "help" };
  if (e.key === "Escape") return { kind: "escape" };
  if (e.key === "Delete" || e.key === "Backspace") return { kind: "deleteStroke" };
  if (e.key === "Home") return { kind: "resetView" };
  if (e.key === "[") return { kind: "radius", factor: 1 / 1.2 };
  if (e.key === "]") return { kind: "radius", factor: 1.2 };
  if (e.key === "-" || e.key === "_") return { kind: "exposure", delta: -0.5 };
  if (e.key === "=" || e.key === "+") return { kind: "exposure", delta: 0.5 };
  if (e.shiftKey) return null;
  if (key in TOOL_KEYS) return { kind: "tool", tool: TOOL_KEYS[key] };
  if (key === "h") return { kind: "toggleHidden" };
  if (key === "f") return { kind: "frame" };
  return null;
}

/** True when keys typed now belong to a text field (input, textarea, select, contenteditable). */
export function isEditable(target: EventTarget | null): boolean {
  if (!(target instanceof HTMLElement)) return false;
  if (target.isContentEditable) return true;
  if (target instanceof HTMLTextAreaElement || target instanceof HTMLSelectElement) return true;
  if (target instanceof HTMLInputElement) {
    return !["range", "checkbox", "radio", "button", "submit", "reset", "file", "color"].includes(target.type);
  }
  return false;
}
