// Rotate: grab a lit (or dark) spot and drag it; the server turns the environment by the
// smallest rotation that carries the grabbed light to the cursor (envpaint/grab.py) and
// streams lighting frames as it goes. A press off the model says why nothing happens.

import type { App } from "../app";
import type { Vec3 } from "../protocol.gen";
import { perFrame, type Tool } from "./tool";

export class RotateTool implements Tool {
  readonly id = "rotate" as const;
  readonly leftButton = "tool" as const;
  readonly cursor = "grab";
  readonly hint = "Rotate: drag a highlight or a shadow across the model to turn the lighting.";
  private active = false;
  private readonly moves = perFrame<Vec3>((point) => this.app.conn.send({ type: "rotate.move", point }));

  constructor(private readonly app: App) {}

  down(e: PointerEvent): void {
    const hit = this.app.view.raycast(e.clientX, e.clientY);
    if (!hit) {
      this.app.messages.info("Start the drag on the model to grab its light");
      return;
    }
    if (this.app.conn.send({ type: "rotate.start", point: hit.point, eye: this.app.view.eye }) < 0) return;
    this.active = true;
    this.app.view.renderer.domElement.style.cursor = "grabbing";
  }

  move(e: PointerEvent): void {
    if (!this.active) return;
    const hit = this.app.view.raycast(e.clientX, e.clientY);
    if (hit) this.moves.push(hit.point); // off the model: keep the last target
  }

  up(e: PointerEvent): void {
    if (!this.active) return;
    this.move(e);
    this.moves.flush();
    this.end();
  }

  cancel(): void {
    if (this.active) this.end();
  }

  private end(): void {
    this.active = false;
    this.moves.drop();
    this.app.conn.send({ type: "rotate.end" });
    this.app.view.renderer.domElement.style.cursor = this.cursor;
  }
}
