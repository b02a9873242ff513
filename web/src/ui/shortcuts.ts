// The page's key handling: commandFor() decides, this applies.

import type { App } from "../app";
import { commandFor, isEditable, type Command } from "../keys";
import { clampRadiusPx } from "../tools/brushMath";
import { VERSION_KEPT } from "./history";
import { deleteSelected, toggleSelectedHidden } from "./strokes";

export interface ShortcutTargets {
  toggleHelp(open?: boolean): void;
  helpOpen(): boolean;
  cancelTool(): void;
  resetView(): void;
  /** Frame the non-ground objects (F). */
  frame(): void;
}

export function installShortcuts(app: App, t: ShortcutTargets): void {
  window.addEventListener("keydown", (e) => {
    const cmd = commandFor(e, isEditable(e.target));
    if (!cmd) return;
    if (e.repeat && (cmd.kind === "undo" || cmd.kind === "redo" || cmd.kind === "help" || cmd.kind === "keepVersion")) {
      if (cmd.kind === "keepVersion") e.preventDefault();
      return;
    }
    if (t.helpOpen() && cmd.kind !== "help" && cmd.kind !== "escape") return;
    e.preventDefault();
    run(app, cmd, t);
  });
}

function run(app: App, cmd: Command, t: ShortcutTargets): void {
  const { store, conn } = app;
  switch (cmd.kind) {
    case "tool": return store.setTool(cmd.tool);
    case "radius": {
      const r = store.brush.radiusPx;
      const next = Math.round(r * cmd.factor);
      return store.setBrush({ radiusPx: clampRadiusPx(next === r ? r + Math.sign(cmd.factor - 1) : next) });
    }
    case "exposure": return store.setExposure(Math.round((store.exposure + cmd.delta) * 10) / 10);
    case "undo": if (store.state?.canUndo) conn.send({ type: "undo" }); return;
    case "redo": if (store.state?.canRedo) conn.send({ type: "redo" }); return;
    case "help": return t.toggleHelp();
    case "escape":
      if (t.helpOpen()) return t.toggleHelp(false);
      t.cancelTool();
      return store.select(null);
    case "deleteStroke": return deleteSelected(app);
    case "toggleHidden": return toggleSelectedHidden(app);
    case "resetView": return t.resetView();
    case "frame": return t.frame();
    case "keepVersion": return keepVersion(app);
  }
}

/** Ctrl+S: the saved design becomes a kept version (the Versions panel lists it). */
function keepVersion(app: App): void {
  app.conn.request({ type: "history.keep" }).reply.then(
    (ack) => {
      window.dispatchEvent(new Event(VERSION_KEPT));
      app.messages.info(ack.kept ? "Kept a version (Versions panel)" : "Already kept: the newest version is this design");
    },
    (err: unknown) => app.fail(err));
}
