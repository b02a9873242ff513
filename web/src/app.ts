// What every tool and panel is handed: the store, the connection, HTTP, the view, messages.

import type { RGB } from "./colour";
import type { Connection } from "./net/connection";
import type { Http } from "./net/http";
import type { Store } from "./store";
import type { Viewport } from "./view/viewport";
import type { Messages } from "./ui/message";

export interface Timings {
  /** ms since navigation start until the first shaded frame was drawn. */
  firstShadedFrameMs: number | null;
  /** ms from releasing a stroke until the lighting frame answering its stroke.add was drawn. */
  lastStrokeToViewMs: number | null;
  /** When (performance.now()) the page last chose the view of a project that has none saved. */
  firstViewChosenMs: number | null;
}

export interface App {
  store: Store;
  conn: Connection;
  http: Http;
  view: Viewport;
  messages: Messages;
  timings: Timings;
  /** Called with the seq of a stroke.add when the stroke is released (for timings). */
  strokeReleased(seq: number): void;
  /** The eyedropper on the background plate: mean linear RGB around plate pixel (x, y) (plate.pick). */
  pickPlate(x: number, y: number): Promise<RGB>;
  /** Shows a failed request's reason, unless the server's own error message already did. */
  fail(err: unknown): void;
}
