// GPU pacing. On a software rasteriser (SwiftShader), where one PRT pass can take seconds, a
// stream of frames (a drag) would queue faster than they are drawn and the page would stop
// answering input; so within a stream, the next frame waits until the GPU has finished the
// last one, and after one that kept it busy longer than FRAME_BUDGET_MS it stays idle as long
// again. On a real GPU a frame takes milliseconds and nothing waits.
//
// The time is the frame's own, never the wall clock since it was sent: a timer query
// (EXT_disjoint_timer_query_webgl2) where the browser has one, else a fence counted only up to
// the last look that found the frame unfinished. And a request after a quiet spell (QUIET_MS
// without one) is no stream: it is drawn in the next frame, whatever the GPU is still doing.

/** Frames up to this long (ms) are followed at once. */
export const FRAME_BUDGET_MS = 50;
/** A request this long (ms) after the one before it ends a quiet spell. */
export const QUIET_MS = 500;
/** How often to look again while a frame is still being drawn (ms). */
export const POLL_MS = 20;

/** Measures one frame at a time on the GPU. */
export interface FrameProbe {
  /** What measures: "timer query" or "fence". */
  readonly kind: string;
  /** Before the frame's draw calls (drops any frame still measured). */
  begin(): void;
  /** After them. */
  end(): void;
  /** null while the frame is being drawn; then its GPU time in ms, or NaN when the probe only
   * tells that it is done (a fence). */
  poll(): number | null;
}

/** A WebGL2 fence: tells when the frame is done, not how long it took. */
export function fenceProbe(gl: WebGL2RenderingContext): FrameProbe {
  let sync: WebGLSync | null = null;
  return {
    kind: "fence",
    begin() {
      if (sync) gl.deleteSync(sync);
      sync = null;
    },
    end() {
      sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
      gl.flush();
    },
    poll() {
      if (!sync) return Number.NaN;
      if (gl.getSyncParameter(sync, gl.SYNC_STATUS) !== gl.SIGNALED) return null;
      gl.deleteSync(sync);
      sync = null;
      return Number.NaN;
    },
  };
}

interface TimerQueryExt {
  TIME_ELAPSED_EXT: number;
  GPU_DISJOINT_EXT: number;
}

/** EXT_disjoint_timer_query_webgl2: the GPU's own time for the frame (NaN if disjoint). */
export function timerQueryProbe(gl: WebGL2RenderingContext, ext: TimerQueryExt): FrameProbe {
  let query: WebGLQuery | null = null;
  const drop = () => {
    if (query) gl.deleteQuery(query);
    query = null;
  };
  return {
    kind: "timer query",
    begin() {
      drop();
      query = gl.createQuery();
      if (query) gl.beginQuery(ext.TIME_ELAPSED_EXT, query);
    },
    end() {
      if (query) gl.endQuery(ext.TIME_ELAPSED_EXT);
      gl.flush();
    },
    poll() {
      if (!query) return Number.NaN;
      if (!gl.getQueryParameter(query, gl.QUERY_RESULT_AVAILABLE)) return null;
      const disjoint = Boolean(gl.getParameter(ext.GPU_DISJOINT_EXT));
      const ms = disjoint ? Number.NaN : Number(gl.getQueryParameter(query, gl.QUERY_RESULT)) / 1e6;
      drop();
      return ms;
    },
  };
}

/** The timer query where the browser has it, else a fence. */
export function frameProbe(gl: WebGL2RenderingContext): FrameProbe {
  const ext = gl.getExtension("EXT_disjoint_timer_query_webgl2") as TimerQueryExt | null;
  return ext ? timerQueryProbe(gl, ext) : fenceProbe(gl);
}

export class GpuPacer {
  private inFlight = false;
  private startedAt = 0;
  /** The last time the frame in flight was seen unfinished: it ended after this. */
  private busyAt = 0;
  private readyAt = 0;
  private lastRequestAt = Number.NEGATIVE_INFINITY;
  /** How long the last measured frame kept the GPU busy, ms (0 until measured). */
  lastGpuMs = 0;

  constructor(readonly probe: FrameProbe, private readonly now: () => number = () => performance.now()) {}

  /** Call on every request for a frame. True when it ends a quiet spell: draw it at once. */
  request(): boolean {
    const now = this.now();
    const quiet = now - this.lastRequestAt >= QUIET_MS;
    this.lastRequestAt = now;
    return quiet;
  }

  /** Call right before a frame's draw calls. */
  frameStarted(): void {
    this.probe.begin();
    this.startedAt = this.now();
  }

  /** Call right after submitting them. */
  frameSubmitted(): void {
    this.probe.end();
    this.inFlight = true;
    this.busyAt = this.now();
  }

  /** What the pacer knows now, without looking at the GPU. */
  get state(): { probe: string; inFlight: boolean; lastGpuMs: number; restMs: number } {
    return { probe: this.probe.kind, inFlight: this.inFlight, lastGpuMs: this.lastGpuMs, restMs: Math.max(0, this.readyAt - this.now()) };
  }

  /** Within a stream: ms to wait before the next frame may be submitted (0: now). */
  waitMs(): number {
    const now = this.now();
    if (this.inFlight) {
      const ms = this.probe.poll();
      if (ms === null) {
        this.busyAt = now;
        return POLL_MS;
      }
      this.inFlight = false;
      // a fence: the frame took at least until it was last seen busy (idle time never counts)
      this.lastGpuMs = Number.isNaN(ms) ? this.busyAt - this.startedAt : ms;
      this.readyAt = this.lastGpuMs > FRAME_BUDGET_MS ? this.busyAt + this.lastGpuMs : 0;
    }
    return Math.max(0, this.readyAt - now);
  }
}
