// A viewport tool gets the left button's pointer events (down, move while pressed, up).

import type { ToolId } from "../keys";
import type { LeftButton } from "../view/viewport";

export interface Tool {
  readonly id: ToolId;
  /** "orbit": the left button orbits and the tool gets no events. */
  readonly leftButton: LeftButton;
  readonly cursor: string;
  /** A one-line hint for the status bar. */
  readonly hint: string;
  down?(e: PointerEvent): void;
  move?(e: PointerEvent): void;
  up?(e: PointerEvent): void;
  /** The pointer was lost or the tool changed mid-drag. */
  cancel?(): void;
  /** The pointer moves over the view with no button down; `null`: it left, or the tool changed. */
  hover?(e: PointerEvent | null): void;
}

/** Calls `fn` with the newest value at most once per animation frame. */
export function perFrame<T>(fn: (value: T) => void): { push(value: T): void; flush(): void; drop(): void } {
  let pending: { value: T } | null = null;
  let frame = 0;
  const run = () => {
    frame = 0;
    if (pending) { const v = pending.value; pending = null; fn(v); }
  };
  return {
    push(value: T) { pending = { value }; if (!frame) frame = requestAnimationFrame(run); },
    flush() { if (frame) cancelAnimationFrame(frame); run(); },
    drop() { if (frame) cancelAnimationFrame(frame); frame = 0; pending = null; },
  };
}
