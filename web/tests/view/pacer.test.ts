import { describe, expect, it } from "vitest";
import { FRAME_BUDGET_MS, GpuPacer, POLL_MS, QUIET_MS, type FrameProbe } from "../../src/view/pacer";

/** A fake clock and a frame probe the test finishes by hand (a fence, or a timer query). */
function rig(kind: "fence" | "timer" = "fence") {
  const clock = { t: 1000 };
  let state: "idle" | "busy" | "done" = "idle";
  let gpuMs = Number.NaN;
  const probe: FrameProbe = {
    kind,
    begin: () => { state = "idle"; },
    end: () => { state = "busy"; },
    poll: () => (state === "busy" ? null : kind === "timer" ? gpuMs : Number.NaN),
  };
  const pacer = new GpuPacer(probe, () => clock.t);
  /** Draws a frame at the clock's time: `cpuMs` to submit it. */
  const frame = (cpuMs = 1) => { pacer.frameStarted(); clock.t += cpuMs; pacer.frameSubmitted(); };
  /** The GPU finishes the frame in flight (after `ms` of GPU time, for the timer query). */
  const finish = (ms = Number.NaN) => { state = "done"; gpuMs = ms; };
  /** Asks every POLL_MS (as the viewport's timer does) until the frame is seen done. */
  const pollUntil = (doneAt: number) => {
    while (pacer.waitMs() === POLL_MS && clock.t < doneAt + 10 * POLL_MS) {
      clock.t += POLL_MS;
      if (clock.t >= doneAt) finish();
    }
  };
  return { clock, pacer, frame, finish, pollUntil };
}

describe("GpuPacer", () => {
  it("a fast frame is followed at once", () => {
    const { pacer, frame, finish } = rig();
    frame();
    finish();
    expect(pacer.waitMs()).toBe(0);
  });

  it("waits (polling) while the frame is still being drawn", () => {
    const { pacer, frame, clock } = rig();
    frame();
    expect(pacer.waitMs()).toBe(POLL_MS);
    clock.t += 500;
    expect(pacer.waitMs()).toBe(POLL_MS);
  });

  it("after a slow frame (software rasteriser) leaves the GPU idle as long as the frame took", () => {
    const { pacer, frame, clock, pollUntil } = rig();
    const start = clock.t;
    frame();
    pollUntil(start + 2000); // a 2 s frame, watched while it is drawn
    const gpu = pacer.lastGpuMs;
    expect(gpu).toBeGreaterThan(2000 - 2 * POLL_MS);
    expect(gpu).toBeLessThanOrEqual(2000);
    const wait = pacer.waitMs();
    expect(wait).toBeGreaterThan(gpu - 2 * POLL_MS);
    expect(wait).toBeLessThanOrEqual(gpu);
    clock.t += wait;
    expect(pacer.waitMs()).toBe(0);
  });

  it("after an idle spell the next frame goes at once: idle time is not the GPU's", () => {
    // the bug this guards: the fence was read only at the next request, so 8 s of idling
    // counted as an 8 s frame and the next frame waited 8 s more
    const { pacer, frame, finish, clock } = rig();
    frame(5);
    finish(); // done soon, but nobody looks until the user acts again
    clock.t += 8000;
    expect(pacer.waitMs()).toBe(0);
    expect(pacer.lastGpuMs).toBeLessThanOrEqual(5);
  });

  it("after an idle spell that followed a slow frame, too", () => {
    const { pacer, frame, clock, pollUntil } = rig();
    const start = clock.t;
    frame();
    pollUntil(start + 3000);
    clock.t += 10_000; // the user looks at the result for 10 s
    expect(pacer.waitMs()).toBe(0);
    frame(); // the next frame: slow again, but measured on its own
    expect(pacer.waitMs()).toBe(POLL_MS);
  });

  it("a timer query's GPU time is taken as it is, whenever it is read", () => {
    const { pacer, frame, finish, clock } = rig("timer");
    frame();
    finish(400);
    expect(pacer.waitMs()).toBeGreaterThan(FRAME_BUDGET_MS); // read at once: rest for the frame
    expect(pacer.lastGpuMs).toBe(400);
    frame();
    finish(400);
    clock.t += 6000; // read after an idle spell: the frame's time is still 400 ms, and over
    expect(pacer.waitMs()).toBe(0);
    expect(pacer.lastGpuMs).toBe(400);
  });

  it("frames under the budget never wait, however they are measured", () => {
    const { pacer, frame, finish } = rig("timer");
    frame();
    finish(FRAME_BUDGET_MS - 1);
    expect(pacer.waitMs()).toBe(0);
  });

  it("a request after a quiet spell ends it (draw at once); requests in a stream do not", () => {
    const { pacer, clock } = rig();
    expect(pacer.request()).toBe(true); // the first request ever
    clock.t += 16;
    expect(pacer.request()).toBe(false); // a drag: one request a frame
    clock.t += 16;
    expect(pacer.request()).toBe(false);
    clock.t += QUIET_MS;
    expect(pacer.request()).toBe(true);
  });

  it("the quiet spell is the requests', not the GPU's: a slow frame still drawn does not make a stream", () => {
    // idle 6 s while SwiftShader still draws the frame of a page load: the change is no stream
    const { pacer, frame, clock } = rig();
    pacer.request();
    frame();
    clock.t += 6000;
    expect(pacer.waitMs()).toBe(POLL_MS); // the GPU is busy ...
    expect(pacer.request()).toBe(true); // ... but the view draws the change at once
  });
});
