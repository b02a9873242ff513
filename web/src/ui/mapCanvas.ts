// The map canvas: the current environment in lat-long (the lighting frame's 'env' preview,
// Mitsuba layout, at the view's exposure) with every placed light's outline where it shows
// (state.lights, world frame; turned live with a rotate drag) and, under them, every
// stroke's region (where on the sphere it asks for light, ui/strokeRegion.ts) as a faint
// blob in its colour. A press on a light selects it, a drag moves it and its release sends
// one light.update with the new centre; meanwhile the canvas draws the dragged light itself
// (as it does a light the light tool drags on the model: store.lightDrag) and each new
// position goes to the engine as light.drag, at most once a frame, so the model's shading
// follows the light live (the newest position wins there too). A press on a
// region selects its stroke, hovering it marks the stroke's row. The light tool's hover
// marker (store.lightMarker) shows where the surface point under the cursor would send a light.

import type { App } from "../app";
import type { LightState, StrokeState, Vec3 } from "../protocol.gen";
import { cssColour, type RGB } from "../colour";
import {
  canvasToMap, contains, directionToMap, imageRows, mapToCanvas, mapToDirection, outline, polylines, rotate, rotateBack, type V3,
} from "../tools/lightMath";
import { perFrame } from "../tools/tool";
import { h } from "./dom";
import { toneMap } from "./environment";
import { cellAt, regionCells, regionEdges, REGION_COLS, REGION_ROWS, strokeDirections } from "./strokeRegion";

const TITLE = "The environment with its lights and the strokes' regions: drag a light to move it, click a region to select its stroke";

/** Within this many CSS px of a light's centre a press picks it, outside its shape too. */
const PICK_PX = 10;

interface Drag {
  id: string;
  pointer: number;
  /** Canvas offset of the light's centre from the pointer at the press. */
  dx: number;
  dy: number;
  startX: number;
  startY: number;
  /** Client position at the press: a drag follows the pointer's movement from there, so the
   * canvas moving on the page meanwhile (the list's rows change with the selection) is no drag. */
  clientX: number;
  clientY: number;
  centre: Vec3 | null;
}

/** A stroke's region: its directions (environment frame) and their cells as last drawn. */
interface Region {
  /** The state's stroke it was made for (a new state: the key is compared). */
  source: StrokeState;
  key: string;
  directions: V3[];
  turn: string;
  cells: Uint8Array;
  count: number;
}

export class MapCanvas {
  readonly el: HTMLCanvasElement;
  private readonly ctx: CanvasRenderingContext2D;
  private readonly image = document.createElement("canvas");
  private marker: Vec3 | null = null;
  private drag: Drag | null = null;
  /** A released drag's centre, drawn until the state that answers it comes. */
  private pending: { id: string; centre: Vec3 } | null = null;
  private frame = 0;
  private readonly regions = new Map<string, Region>();
  /** The stroke whose region the pointer is over. */
  private hovered: string | null = null;
  /** A light the light tool is dragging on the model. */
  private toolDrag: { id: string; centre: Vec3 } | null = null;
  /** The dragged light's newest position for the engine (light.drag), once a frame. */
  private readonly live = perFrame<{ id: string; centre: Vec3 }>(({ id, centre }) => {
    this.previewed = this.app.conn.send({ type: "light.drag", id, centre }) >= 0 || this.previewed;
  });
  /** A light.drag of this drag reached the engine (a cancel sends preview.drop). */
  private previewed = false;

  constructor(private readonly app: App) {
    this.el = h("canvas", {
      class: "light-map", "data-testid": "light-map", role: "img", tabindex: 0,
      "aria-label": "Map of the environment (lat-long, up at the top, +Z at the centre) with the placed lights",
      title: TITLE,
    });
    this.ctx = this.el.getContext("2d")!;
    const { store } = app;
    store.on("lighting", ({ arrays }) => { if (arrays.env) this.drawImage(); this.request(); });
    store.on("exposure", () => { this.drawImage(); this.request(); });
    store.on("state", () => { this.pending = null; this.request(); });
    store.on("selection", () => this.request());
    store.on("lightMarker", (d) => { this.marker = d; this.request(); });
    store.on("scene", () => { this.regions.clear(); this.request(); });
    store.on("lightDrag", (d) => {
      if (d?.released) this.pending = { id: d.id, centre: d.centre };
      else if (!d) this.pending = null; // cancelled, or its update failed
      this.toolDrag = d && !d.released ? { id: d.id, centre: d.centre } : null;
      this.request();
    });
    this.el.addEventListener("pointerdown", (e) => this.down(e));
    this.el.addEventListener("pointermove", (e) => this.move(e));
    this.el.addEventListener("pointerup", (e) => this.up(e));
    this.el.addEventListener("pointercancel", () => this.cancel());
    this.el.addEventListener("lostpointercapture", () => this.cancel());
    this.el.addEventListener("pointerleave", () => this.hover(null));
    new ResizeObserver(() => this.request()).observe(this.el);
  }

  /** Client (CSS px) position of a world direction on the canvas. */
  toClient(d: V3): [number, number] {
    const r = this.el.getBoundingClientRect();
    const { u, t } = directionToMap(d);
    const [x, y] = mapToCanvas(u, t, r.width, r.height);
    return [r.left + x, r.top + y];
  }

  /** The light as drawn now: the dragged one at its drag position. */
  private shown(l: LightState): LightState {
    if (this.drag?.id === l.id && this.drag.centre) return { ...l, centre: this.drag.centre };
    if (this.toolDrag?.id === l.id) return { ...l, centre: this.toolDrag.centre };
    return this.pending?.id === l.id ? { ...l, centre: this.pending.centre } : l;
  }

  /** World directions as displayed: state.lights are at the committed rotation, the
   * preview at the lighting frame's (they differ during a rotate drag). */
  private displayed(d: V3): V3 {
    const committed = this.app.store.state?.rotation, live = this.app.store.lighting?.frame.rotation;
    if (!committed || !live || committed.every((v, k) => v === live[k])) return d;
    return rotate(live as V3, rotateBack(committed as V3, d));
  }

  private drawImage(): void {
    const env = this.app.store.lighting?.env;
    if (!env || env.shape.length !== 3) return;
    const [rows, cols] = env.shape;
    if (this.image.width !== cols || this.image.height !== rows) { this.image.width = cols; this.image.height = rows; }
    const ictx = this.image.getContext("2d")!;
    const img = ictx.createImageData(cols, rows);
    toneMap(env.data, cols, rows, this.app.store.exposure, img.data);
    ictx.putImageData(img, 0, 0);
  }

  private request(): void {
    if (!this.frame) this.frame = requestAnimationFrame(() => { this.frame = 0; this.draw(); });
  }

  private draw(): void {
    const { el, ctx } = this;
    const ratio = window.devicePixelRatio || 1;
    const w = el.clientWidth, hgt = el.clientHeight;
    if (!w || !hgt) return;
    if (el.width !== Math.round(w * ratio) || el.height !== Math.round(hgt * ratio)) {
      el.width = Math.round(w * ratio); el.height = Math.round(hgt * ratio);
    }
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.fillStyle = "#000";
    ctx.fillRect(0, 0, w, hgt);
    if (this.image.height > 1) {
      const band = imageRows(this.image.height, hgt);
      ctx.imageSmoothingEnabled = true;
      ctx.drawImage(this.image, 0, band.top, w, band.height);
    }
    const selected = this.app.store.selected;
    this.drawRegions(w, hgt, selected);
    for (const light of this.app.store.state?.lights ?? []) {
      const l = this.shown(light);
      const on = l.id === selected;
      ctx.setLineDash(l.hidden ? [4, 3] : []);
      ctx.lineWidth = on ? 2 : 1.25;
      ctx.strokeStyle = on ? "#7fb6ff" : "rgba(255, 214, 102, 0.95)";
      for (const line of polylines(outline(l).map((d) => this.displayed(d)), w, hgt)) {
        ctx.beginPath();
        line.forEach(([x, y], k) => (k ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
        ctx.stroke();
      }
      const { u, t } = directionToMap(this.displayed(l.centre));
      const [cx, cy] = mapToCanvas(u, t, w, hgt);
      ctx.setLineDash([]);
      ctx.fillStyle = ctx.strokeStyle;
      ctx.beginPath(); ctx.arc(cx, cy, on ? 3 : 2, 0, 2 * Math.PI); ctx.fill();
    }
    if (this.marker) {
      const { u, t } = directionToMap(this.marker);
      const [x, y] = mapToCanvas(u, t, w, hgt);
      ctx.setLineDash([]);
      ctx.lineWidth = 1.5;
      ctx.strokeStyle = "#ff5fd2";
      ctx.beginPath();
      ctx.arc(x, y, 6, 0, 2 * Math.PI);
      ctx.moveTo(x - 10, y); ctx.lineTo(x - 3, y); ctx.moveTo(x + 3, y); ctx.lineTo(x + 10, y);
      ctx.moveTo(x, y - 10); ctx.lineTo(x, y - 3); ctx.moveTo(x, y + 3); ctx.lineTo(x, y + 10);
      ctx.stroke();
    }
    this.el.dataset.lights = String(this.app.store.state?.lights?.length ?? 0);
    this.el.dataset.marker = this.marker ? "shown" : "none";
    this.el.dataset.dragging = this.drag?.centre ? this.drag.id : this.toolDrag?.id ?? "";
  }

  /** The region of a stroke, its directions computed again when the stroke or the scene
   * changed, its cells when the rotation shown did. */
  private region(s: StrokeState): Region | null {
    const arrays = this.app.store.scene?.arrays;
    const positions = arrays?.positions?.data, normals = arrays?.normals?.data;
    if (!positions || !normals) return null;
    let r = this.regions.get(s.id);
    if (r?.source !== s) {
      const key = JSON.stringify([s.brush, s.radius, s.eye, s.rotation, s.points]);
      if (r?.key === key) r.source = s;
      else {
        r = { source: s, key, directions: strokeDirections(s, positions, normals), turn: "", cells: new Uint8Array(0), count: 0 };
        this.regions.set(s.id, r);
      }
    }
    const angles = (this.app.store.lighting?.frame.rotation ?? this.app.store.state?.rotation ?? null) as V3 | null;
    const turn = JSON.stringify(angles);
    if (r.turn !== turn) {
      r.cells = regionCells(r.directions, angles);
      r.count = r.cells.reduce((a, b) => a + b, 0);
      r.turn = turn;
    }
    return r;
  }

  /** The strokes drawn with a region (not orphaned), in list order. */
  private regionStrokes(): { stroke: StrokeState; region: Region }[] {
    const strokes = this.app.store.state?.strokes ?? [];
    const live = new Set(strokes.map((s) => s.id));
    for (const id of [...this.regions.keys()]) if (!live.has(id)) this.regions.delete(id);
    const out: { stroke: StrokeState; region: Region }[] = [];
    for (const stroke of strokes) {
      if (stroke.orphaned) continue;
      const region = this.region(stroke);
      if (region && region.count) out.push({ stroke, region });
    }
    return out;
  }

  private drawRegions(w: number, hgt: number, selected: string | null): void {
    const { ctx } = this;
    const cw = w / REGION_COLS, ch = hgt / REGION_ROWS;
    const shown = this.regionStrokes();
    // the selected and the hovered stroke's regions last, on top
    const rank = (id: string) => (id === selected ? 2 : id === this.hovered ? 1 : 0);
    shown.sort((a, b) => rank(a.stroke.id) - rank(b.stroke.id));
    for (const { stroke, region } of shown) {
      const on = stroke.id === selected, over = stroke.id === this.hovered;
      const colour = cssColour(stroke.color as RGB);
      ctx.globalAlpha = stroke.hidden ? 0.12 : on || over ? 0.45 : 0.25;
      ctx.fillStyle = colour;
      for (let k = 0; k < region.cells.length; k++) {
        if (region.cells[k]) ctx.fillRect((k % REGION_COLS) * cw, Math.floor(k / REGION_COLS) * ch, cw + 0.5, ch + 0.5);
      }
      ctx.globalAlpha = stroke.hidden ? 0.4 : 0.9;
      ctx.setLineDash(stroke.hidden ? [3, 3] : []);
      ctx.beginPath();
      for (const [x0, y0, x1, y1] of regionEdges(region.cells, w, hgt)) { ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); }
      // a dark halo under the outline: the map around a stroke's region is often its colour
      ctx.lineWidth = on ? 3.5 : 2.5;
      ctx.strokeStyle = "rgba(0, 0, 0, 0.5)";
      ctx.stroke();
      ctx.lineWidth = on ? 2 : 1;
      // a dark (shadow) stroke's outline in grey, so it shows on a dark map
      ctx.strokeStyle = on ? "#7fb6ff" : luminance(stroke.color) < 0.05 ? "#9aa4b2" : colour;
      ctx.stroke();
    }
    ctx.globalAlpha = 1;
    this.el.dataset.regions = shown.map((s) => s.stroke.id).join(" ");
    this.el.dataset.hovered = this.hovered ?? "";
    this.el.dataset.selectedRegion = shown.some((s) => s.stroke.id === selected) ? selected! : "";
  }

  /** The stroke whose region holds a canvas position (CSS px): the smallest region there. */
  private strokeAt(x: number, y: number): string | null {
    const cell = cellAt(x, y, this.el.clientWidth, this.el.clientHeight);
    let best: string | null = null, bestCount = Infinity;
    for (const { stroke, region } of this.regionStrokes()) {
      if (region.cells[cell] && region.count < bestCount) { best = stroke.id; bestCount = region.count; }
    }
    return best;
  }

  private hover(id: string | null): void {
    if (id === this.hovered) return;
    this.hovered = id;
    this.app.store.emit("mapHover", id);
    const s = this.app.store.stroke(id);
    this.el.title = s ? `${s.name}: click to select it` : TITLE;
    this.request();
  }

  /** The light under a canvas position (CSS px): the last drawn containing it, else the
   * nearest centre within PICK_PX. */
  private lightAt(x: number, y: number): LightState | null {
    const w = this.el.clientWidth, hgt = this.el.clientHeight;
    const { u, t } = canvasToMap(x, y, w, hgt);
    const d = mapToDirection(u, t);
    const lights = this.app.store.state?.lights ?? [];
    for (let k = lights.length - 1; k >= 0; k--) {
      if (contains({ ...lights[k], centre: this.displayed(lights[k].centre) }, d)) return lights[k];
    }
    let best: LightState | null = null, bestD = PICK_PX;
    for (const l of lights) {
      const m = directionToMap(this.displayed(l.centre));
      const [cx, cy] = mapToCanvas(m.u, m.t, w, hgt);
      const dist = Math.min(...[-w, 0, w].map((s) => Math.hypot(cx + s - x, cy - y)));
      if (dist < bestD) { bestD = dist; best = l; }
    }
    return best;
  }

  private local(e: PointerEvent): [number, number] {
    const r = this.el.getBoundingClientRect();
    return [e.clientX - r.left, e.clientY - r.top];
  }

  private down(e: PointerEvent): void {
    if (e.button !== 0) return;
    const [x, y] = this.local(e);
    const light = this.lightAt(x, y);
    const { store } = this.app;
    if (!light) {
      const stroke = this.strokeAt(x, y);
      if (stroke) store.select(stroke);
      else if (store.selected) store.select(null);
      return;
    }
    store.select(light.id);
    const m = directionToMap(this.displayed(light.centre));
    const [cx, cy] = mapToCanvas(m.u, m.t, this.el.clientWidth, this.el.clientHeight);
    let dx = cx - x;
    if (Math.abs(dx) > this.el.clientWidth / 2) dx -= Math.sign(dx) * this.el.clientWidth; // pressed across the seam
    this.drag = { id: light.id, pointer: e.pointerId, dx, dy: cy - y, startX: x, startY: y, clientX: e.clientX, clientY: e.clientY, centre: null };
    this.el.setPointerCapture(e.pointerId);
    this.el.style.cursor = "grabbing";
  }

  private move(e: PointerEvent): void {
    const d = this.drag;
    if (!d || e.pointerId !== d.pointer) {
      const [x, y] = this.local(e);
      const light = this.lightAt(x, y), stroke = light ? null : this.strokeAt(x, y);
      this.el.style.cursor = light ? "grab" : stroke ? "pointer" : "";
      this.hover(stroke);
      return;
    }
    const x = d.startX + e.clientX - d.clientX, y = d.startY + e.clientY - d.clientY;
    if (!d.centre && Math.hypot(x - d.startX, y - d.startY) < 2) return;
    const { u, t } = canvasToMap(x + d.dx, y + d.dy, this.el.clientWidth, this.el.clientHeight);
    // the canvas shows the preview's rotation: back to the committed one, which the update is in
    d.centre = this.committed(mapToDirection(u, t)) as Vec3;
    this.live.push({ id: d.id, centre: d.centre });
    this.request();
  }

  private up(e: PointerEvent): void {
    const d = this.drag;
    if (!d || e.pointerId !== d.pointer) return;
    this.move(e);
    this.drag = null;
    this.live.drop();
    this.previewed = false;
    this.el.style.cursor = "";
    if (d.centre) {
      this.pending = { id: d.id, centre: d.centre };
      this.app.conn.request({ type: "light.update", id: d.id, centre: d.centre }).reply
        .catch((err: unknown) => { this.pending = null; this.request(); this.app.fail(err); });
    }
    this.request();
  }

  private cancel(): void {
    if (!this.drag) return;
    this.drag = null;
    this.live.drop();
    if (this.previewed) this.app.conn.send({ type: "preview.drop" }); // back to the committed lights
    this.previewed = false;
    this.el.style.cursor = "";
    this.request();
  }

  /** Inverse of displayed(). */
  private committed(d: V3): V3 {
    const committed = this.app.store.state?.rotation, live = this.app.store.lighting?.frame.rotation;
    if (!committed || !live || committed.every((v, k) => v === live[k])) return d;
    return rotate(committed as V3, rotateBack(live as V3, d));
  }
}

function luminance(rgb: readonly number[]): number {
  return 0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2];
}
