// GPU pacing: after a frame, wait until the GPU has finished it (a WebGL2 fence), then leave
// it idle for as long again before the next frame. On a real GPU a frame takes milliseconds
// and this changes nothing; on a software rasteriser, where a PRT pass can take seconds, it
// keeps the page responsive to input instead of queueing frame after frame.

export class GpuPacer {
  private sync: WebGLSync | null = null;
  private submitted = 0;
  private readyAt = 0;
  /** How long the last frame kept the GPU busy, ms (0 until measured). */
  lastGpuMs = 0;

  constructor(private readonly gl: WebGL2RenderingContext) {}

  /** Call right after submitting a frame. */
  frameSubmitted(): void {
    if (this.sync) this.gl.deleteSync(this.sync);
    this.sync = this.gl.fenceSync(this.gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    this.gl.flush();
    this.submitted = performance.now();
  }

  /** ms to wait before the next frame may be submitted (0: now). */
  waitMs(): number {
    const now = performance.now();
    if (this.sync) {
      const status = this.gl.getSyncParameter(this.sync, this.gl.SYNC_STATUS);
      if (status !== this.gl.SIGNALED) return 25; // still busy: look again soon
      this.gl.deleteSync(this.sync);
      this.sync = null;
      this.lastGpuMs = now - this.submitted;
      // idle for as long as the frame took, beyond a frame's worth (no effect on fast GPUs)
      this.readyAt = this.lastGpuMs > 50 ? now + this.lastGpuMs : now;
    }
    return Math.max(0, this.readyAt - now);
  }
}
