// A tiny DOM builder and the few controls every panel uses.

type Attr = string | number | boolean | undefined | null | EventListener;
type Child = Node | string | null | undefined | false;

/** h("button", {class: "x", "data-testid": "y", onclick: fn}, "label") */
export function h<K extends keyof HTMLElementTagNameMap>(tag: K, attrs: Record<string, Attr> = {}, ...children: Child[]): HTMLElementTagNameMap[K] {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs)) {
    if (value === undefined || value === null || value === false) continue;
    if (typeof value === "function") el.addEventListener(key.replace(/^on/, ""), value);
    else if (key === "value" && "value" in el) (el as HTMLInputElement).value = String(value);
    else if (key === "checked" && el instanceof HTMLInputElement) el.checked = Boolean(value);
    else el.setAttribute(key, value === true ? "" : String(value));
  }
  for (const child of children) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child);
  }
  return el;
}

/** An inline SVG icon from a path list (24 x 24 view box, stroked). */
export function icon(paths: string): SVGSVGElement {
  const svg = document.createElementNS("http://www.w3.org/2000/svg", "svg");
  svg.setAttribute("viewBox", "0 0 24 24");
  svg.setAttribute("aria-hidden", "true");
  svg.classList.add("icon");
  svg.innerHTML = paths;
  return svg;
}

/** A collapsible panel of the sidebar. */
export function panel(title: string, testid: string, body: HTMLElement, open = true): HTMLElement {
  const section = h("section", { class: "panel" + (open ? " open" : ""), "data-testid": `panel-${testid}` });
  const header = h("button", { class: "panel-header", type: "button", "aria-expanded": String(open), "data-testid": `panel-${testid}-toggle` },
    h("span", { class: "chevron" }), title);
  header.addEventListener("click", () => {
    const isOpen = section.classList.toggle("open");
    header.setAttribute("aria-expanded", String(isOpen));
  });
  section.append(header, h("div", { class: "panel-body" }, body));
  return section;
}

/** A labelled row: label on the left, controls on the right. */
export function row(label: string, ...controls: Child[]): HTMLElement {
  return h("div", { class: "row" }, h("label", { class: "row-label" }, label), h("div", { class: "row-controls" }, ...controls));
}

export interface Slider {
  el: HTMLElement;
  range: HTMLInputElement;
  number: HTMLInputElement;
  set(value: number): void;
}

/**
 * A slider with a number box. `toSlider`/`fromSlider` map the value to slider space (e.g. log2),
 * `onInput` gets the value as it changes, `onCommit` once the user lets go.
 */
export function slider(opts: {
  testid: string; name: string; min: number; max: number; step: number; value: number;
  numberMin?: number; numberMax?: number; numberStep?: number; digits?: number;
  toSlider?: (v: number) => number; fromSlider?: (s: number) => number;
  onInput: (v: number) => void; onCommit?: (v: number) => void;
}): Slider {
  const to = opts.toSlider ?? ((v: number) => v);
  const from = opts.fromSlider ?? ((s: number) => s);
  const digits = opts.digits ?? 2;
  const range = h("input", { type: "range", min: opts.min, max: opts.max, step: opts.step, "data-testid": opts.testid, "aria-label": opts.name });
  const number = h("input", {
    type: "number", class: "num", step: opts.numberStep ?? "any", min: opts.numberMin, max: opts.numberMax,
    "data-testid": `${opts.testid}-value`, "aria-label": `${opts.name} (value)`,
  });
  const set = (v: number) => {
    range.value = String(to(v));
    if (document.activeElement !== number) number.value = String(Number(v.toFixed(digits)));
  };
  range.addEventListener("input", () => {
    const v = from(Number(range.value));
    number.value = String(Number(v.toFixed(digits)));
    opts.onInput(v);
  });
  range.addEventListener("change", () => opts.onCommit?.(from(Number(range.value))));
  number.addEventListener("change", () => {
    let v = Number(number.value);
    if (!Number.isFinite(v)) return set(from(Number(range.value)));
    if (opts.numberMin !== undefined) v = Math.max(opts.numberMin, v);
    if (opts.numberMax !== undefined) v = Math.min(opts.numberMax, v);
    number.value = String(v);
    range.value = String(to(v));
    opts.onInput(v);
    opts.onCommit?.(v);
  });
  set(opts.value);
  return { el: h("div", { class: "slider" }, range, number), range, number, set };
}

export function button(label: Child, testid: string, onclick: () => void, attrs: Record<string, Attr> = {}): HTMLButtonElement {
  return h("button", { type: "button", class: "btn", "data-testid": testid, onclick: () => onclick(), ...attrs }, label);
}

export function select(testid: string, options: [string, string][], value: string, onchange: (v: string) => void,
  name: string): HTMLSelectElement {
  const el = h("select", { "data-testid": testid, "aria-label": name }, ...options.map(([v, label]) => h("option", { value: v }, label)));
  el.value = value;
  el.addEventListener("change", () => onchange(el.value));
  return el;
}

/** Reads a File chosen through a hidden <input type=file>. */
export function filePicker(testid: string, accept: string, onfile: (f: File) => void, name: string): HTMLInputElement {
  const input = h("input", { type: "file", accept, class: "hidden-file", "data-testid": testid, "aria-label": name });
  input.addEventListener("change", () => {
    const f = input.files?.[0];
    input.value = "";
    if (f) onfile(f);
  });
  return input;
}
