// The designer page: builds the layout, connects to the engine, wires tools, panels and keys.

import "./styles.css";
import type { App } from "./app";
import { installHooks } from "./hooks";
import { Connection, socketUrl, tokenFromSearch } from "./net/connection";
import { RequestError } from "./net/connection";
import { Http } from "./net/http";
import { Session } from "./session";
import { Store } from "./store";
import { ToolController } from "./tools/controller";
import { brushPanel } from "./ui/brush";
import { h, panel } from "./ui/dom";
import { environmentPanel } from "./ui/environment";
import { filesPanel } from "./ui/files";
import { helpOverlay } from "./ui/help";
import { historyPanel } from "./ui/history";
import { lightsPanel } from "./ui/lights";
import { MapCanvas } from "./ui/mapCanvas";
import { photoPanel, PlatePicks } from "./ui/photo";
import { Messages } from "./ui/message";
import { progressBar, ScenePanel } from "./ui/scene";
import { installDrop } from "./ui/drop";
import { installShortcuts } from "./ui/shortcuts";
import { framing } from "./ui/frame";
import { statusBar } from "./ui/status";
import { strokesPanel } from "./ui/strokes";
import { toolStrip, topBar } from "./ui/toolbar";
import { Viewport } from "./view/viewport";

function start(root: HTMLElement): void {
  performance.mark("envpaint:start");
  const token = tokenFromSearch(location.search);
  const store = new Store();
  const messages = new Messages();
  const viewEl = h("main", { class: "viewport", "data-testid": "viewport" });
  root.append(viewEl); // the renderer needs its container in the page to size itself
  let view: Viewport;
  try {
    view = new Viewport(viewEl);
  } catch (err) {
    root.append(messages.el);
    messages.error((err as Error).message);
    return;
  }
  view.onShaderError = (message) => messages.error(message);
  let session: Session | null = null;
  let picks: PlatePicks | null = null;
  const conn = new Connection(socketUrl(location, token), {
    onMessage: (msg, arrays) => { session?.handle(msg, arrays); picks?.receive(msg); },
    onStatus: (status, detail) => store.emit("connection", { status, detail }),
    onBadFrame: (message) => messages.error(message),
  });
  const app: App = {
    store, conn, http: new Http(token), view, messages,
    timings: { firstShadedFrameMs: null, lastStrokeToViewMs: null, firstViewChosenMs: null },
    strokeReleased: (seq) => session?.strokeReleased(seq),
    pickPlate: (x, y) => photo.pick(x, y),
    fail: (err) => { if (!(err instanceof RequestError && err.reply)) messages.error((err as Error).message); },
  };
  session = new Session(app);
  picks = new PlatePicks(app);
  const photo = photoPanel(app, picks);

  const circle = h("div", { class: "brush-circle", "data-testid": "brush-cursor", hidden: true });
  const banner = h("div", { class: "banner", "data-testid": "connection-banner", role: "status", hidden: true });
  store.on("connection", ({ status }) => {
    banner.hidden = status === "open";
    banner.textContent = status === "connecting" ? "Connecting to the envpaint engine…" : "Reconnecting to the envpaint engine…";
    // A restarted engine has a new token: say so instead of retrying silently forever.
    if (status === "reconnecting" && conn.attempts >= 3) {
      fetch(`/?token=${encodeURIComponent(token)}`, { method: "HEAD" }).then((r) => {
        if (r.status === 403 && conn.status !== "open") {
          banner.textContent = "The envpaint engine was restarted: open the new address it printed (this page's token is no longer valid).";
        }
      }, () => {});
    }
  });
  const tools = new ToolController(app, circle);
  const help = helpOverlay();
  const scene = new ScenePanel(app);
  const map = new MapCanvas(app);
  viewEl.append(circle, banner, progressBar(app), h("div", { class: "drop-hint", "data-testid": "drop-hint" }, "Drop a mesh (OBJ, PLY, STL, GLB) or a photo (PNG, JPEG, EXR, HDR)"));

  const sidebar = h("aside", { class: "sidebar", "data-testid": "sidebar" },
    panel("Brush", "brush", brushPanel(app)),
    panel("Strokes", "strokes", strokesPanel(app)),
    panel("Lights", "lights", lightsPanel(app, map)),
    panel("Environment", "environment", environmentPanel(app)),
    panel("Scene", "scene", scene.el),
    panel("Photo", "photo", photo.el),
    panel("Files", "files", filesPanel(app)),
    panel("Versions", "versions", historyPanel(app)),
  );
  root.prepend(topBar(app, () => help.toggle(true)), toolStrip(app));
  root.append(sidebar, statusBar(app, () => tools.current.hint), messages.el, help.el);

  const resetView = () => {
    const cam = session!.openedCamera;
    if (cam) session!.applyCamera(cam.eye, cam.target, cam.fov, true);
  };
  const frame = () => {
    const f = framing(view);
    if (f) session!.applyCamera(f.eye, f.target, view.camera.fov, true);
  };
  installShortcuts(app, { toggleHelp: (open) => help.toggle(open), helpOpen: () => help.open, cancelTool: () => tools.cancel(), resetView, frame });
  installDrop(app, root, { mesh: (f) => scene.openMesh(f), plate: (f) => photo.load(f) });
  installHooks(app, () => session!.ready, (eye, target, fov) => session!.applyCamera(eye, target, fov, true), map);
  conn.start();
}

start(document.getElementById("app")!);
