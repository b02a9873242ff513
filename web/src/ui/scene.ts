// Scene panel: objects and their materials, ground, basis. Edits collect in a draft and go to
// the server as one scene.set ("Apply"), since each one means a new precompute; opening a mesh
// uploads it and applies at once. Also the precompute progress bar with its cancel button.

import type { App } from "../app";
import type { ObjectSettings, SceneSettings } from "../protocol.gen";
import { acceptOf, MESH } from "../filetypes";
import { button, filePicker, h, icon, row, select } from "./dom";
import { ICONS } from "./icons";
import { defaultMaterial, materialEditor, prefixed, type Material } from "./materials";


/** An object name derived from a file name, unique among `taken`. */
export function uniqueName(fileName: string, taken: string[]): string {
  const stem = fileName.replace(/\.[^.]*$/, "").replace(/[^A-Za-z0-9 _.-]+/g, "_").slice(0, 60) || "mesh";
  let name = stem;
  for (let k = 2; taken.includes(name); k++) name = `${stem}-${k}`;
  return name;
}

export class ScenePanel {
  readonly el: HTMLElement;
  private draft: SceneSettings | null = null;
  private readonly objects = h("div", { class: "stack", "data-testid": "scene-objects" });
  private readonly ground = h("input", { type: "checkbox", "data-testid": "ground", "aria-label": "Ground plane" });
  private readonly basis: HTMLSelectElement;
  private readonly apply: HTMLButtonElement;
  private readonly revert: HTMLButtonElement;
  private readonly replace = h("input", { type: "checkbox", "data-testid": "mesh-replace", "aria-label": "Replace the current objects" });

  constructor(private readonly app: App) {
    this.basis = select("basis", [["162", "162 lights"], ["642", "642 lights"], ["2562", "2562 lights (slow: seconds a stroke)"]], "162", (v) => this.edit((d) => { d.basis = Number(v) as 162 | 642 | 2562; }), "Lights (basis)");
    this.ground.addEventListener("change", () => this.edit((d) => { d.ground = this.ground.checked; }));
    this.apply = button("Apply & precompute", "scene-apply", () => this.send(), { class: "btn primary", disabled: true });
    this.revert = button("Revert", "scene-revert", () => { this.draft = null; this.render(); }, { disabled: true });
    const picker = filePicker("mesh-file", acceptOf(MESH), (f) => void this.openMesh(f), "Mesh file");
    const open = button(h("span", { class: "inline" }, icon(ICONS.plus), "Open mesh…"), "mesh-open", () => picker.click());
    this.el = h("div", { class: "stack" },
      this.objects,
      h("div", { class: "inline" }, open, h("label", { class: "check small" }, this.replace, "replace current"), picker),
      h("p", { class: "muted small" }, `${MESH.names} — or drop a file on the page.`),
      row("Ground", h("label", { class: "check" }, this.ground, "plane at y = 0")),
      row("Basis", this.basis),
      h("div", { class: "inline end" }, this.revert, this.apply),
    );
    app.store.on("state", () => { if (!this.dirty) this.draft = null; this.render(); });
  }

  private get current(): SceneSettings | null {
    return this.app.store.state?.scene ?? null;
  }

  private get dirty(): boolean {
    return this.draft !== null && JSON.stringify(this.draft) !== JSON.stringify(this.current);
  }

  private edit(fn: (d: SceneSettings) => void): void {
    const base = this.draft ?? this.current;
    if (!base) return;
    const d = structuredClone(base);
    fn(d);
    this.draft = d;
    this.render();
  }

  private send(scene: SceneSettings | null = this.draft): void {
    if (!scene) return;
    const { reply } = this.app.conn.request({ type: "scene.set", scene });
    reply.then(() => { this.draft = null; this.render(); }, this.app.fail);
  }

  /** Upload a mesh, then add it (or replace the objects with it) in one scene.set. */
  async openMesh(file: File): Promise<void> {
    const base = this.draft ?? this.current;
    if (!base) return;
    let path: string;
    try {
      path = await this.app.http.upload("mesh", file);
    } catch (err) {
      this.app.messages.error(prefixed(file.name, (err as Error).message));
      return;
    }
    const keep = this.replace.checked ? [] : base.objects;
    const obj: ObjectSettings = { name: uniqueName(file.name, keep.map((o) => o.name)), mesh: path, material: defaultMaterial("lambert") };
    this.app.messages.info(`Uploaded ${file.name}; precomputing…`);
    this.send({ ...base, objects: [...keep, obj] as SceneSettings["objects"] });
  }

  private render(): void {
    const scene = this.draft ?? this.current;
    if (!scene) return;
    const dirty = this.dirty;
    this.apply.disabled = !dirty;
    this.revert.disabled = !dirty;
    this.el.classList.toggle("dirty", dirty);
    this.ground.checked = scene.ground;
    this.basis.value = String(scene.basis);
    this.objects.replaceChildren(...scene.objects.map((o, k) => this.objectCard(o, k, scene.objects.length)));
  }

  private objectCard(o: ObjectSettings, k: number, count: number): HTMLElement {
    const setMaterial = (m: Material) => this.edit((d) => { d.objects[k] = { ...d.objects[k], material: m }; });
    const remove = button(icon(ICONS.trash), "scene-object-remove", () => this.edit((d) => {
      d.objects = d.objects.filter((_, j) => j !== k) as SceneSettings["objects"];
    }), { class: "icon-btn small danger", title: "Remove object", "aria-label": `Remove ${o.name}`, disabled: count <= 1 });
    const editor = materialEditor(this.app, k, o.material as Material, o.mesh, setMaterial, (f) => this.app.http.upload("brdf", f));
    return h("div", { class: "card", "data-testid": "scene-object", "data-object": o.name },
      h("div", { class: "inline" }, h("strong", {}, o.name), h("span", { class: "muted mono small path", title: o.mesh }, o.mesh), h("span", { class: "spacer" }), remove),
      editor);
  }
}

/** The precompute progress bar, shown while `progress` messages arrive, with a cancel button. */
export function progressBar(app: App): HTMLElement {
  const bar = h("div", { class: "bar-fill", "data-testid": "progress-bar" });
  const stage = h("span", { class: "small", "data-testid": "progress-stage" });
  const cancel = button("Cancel", "progress-cancel", () => app.conn.send({ type: "precompute.cancel" }), { class: "btn small" });
  const el = h("div", { class: "progress", "data-testid": "progress", hidden: true },
    h("div", { class: "inline" }, stage, h("span", { class: "spacer" }), cancel), h("div", { class: "bar" }, bar));
  app.store.on("progress", (p) => {
    el.hidden = p.done === true;
    stage.textContent = `${p.stage} — ${Math.round(p.fraction * 100)}%`;
    bar.style.width = `${(p.fraction * 100).toFixed(1)}%`;
  });
  app.store.on("scene", () => { el.hidden = true; });
  return el;
}
