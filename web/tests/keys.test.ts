import { describe, expect, it } from "vitest";
import { commandFor, SHORTCUTS, type KeyLike } from "../src/keys";

const key = (k: string, mods: Partial<KeyLike> = {}): KeyLike => ({ key: k, ctrlKey: false, metaKey: false, shiftKey: false, altKey: false, ...mods });

describe("tool shortcuts", () => {
  it("maps B S I R O M to the tools, either case", () => {
    expect(commandFor(key("b"), false)).toEqual({ kind: "tool", tool: "diffuse" });
    expect(commandFor(key("s"), false)).toEqual({ kind: "tool", tool: "specular" });
    expect(commandFor(key("i"), false)).toEqual({ kind: "tool", tool: "eyedropper" });
    expect(commandFor(key("r"), false)).toEqual({ kind: "tool", tool: "rotate" });
    expect(commandFor(key("o"), false)).toEqual({ kind: "tool", tool: "orbit" });
    expect(commandFor(key("m"), false)).toEqual({ kind: "tool", tool: "move" });
    expect(commandFor(key("l"), false)).toEqual({ kind: "tool", tool: "light" });
    expect(commandFor(key("B"), false)).toEqual({ kind: "tool", tool: "diffuse" }); // caps lock
  });

  it("[ and ] shrink and grow the brush; ? and F1 open help", () => {
    const down = commandFor(key("["), false), up = commandFor(key("]"), false);
    expect(down?.kind === "radius" && down.factor < 1).toBe(true);
    expect(up?.kind === "radius" && up.factor > 1).toBe(true);
    expect(commandFor(key("?", { shiftKey: true }), false)).toEqual({ kind: "help" });
    expect(commandFor(key("F1"), false)).toEqual({ kind: "help" });
    expect(commandFor(key("Escape"), false)).toEqual({ kind: "escape" });
  });

  it("ignores tool letters with modifiers (Ctrl+B, Alt+B are not tools)", () => {
    expect(commandFor(key("b", { ctrlKey: true }), false)).toBeNull();
    expect(commandFor(key("b", { altKey: true }), false)).toBeNull();
    expect(commandFor(key("x"), false)).toBeNull();
  });
});

describe("undo keys", () => {
  it("Ctrl+Z undoes; Ctrl+Shift+Z and Ctrl+Y redo; Cmd works like Ctrl", () => {
    expect(commandFor(key("z", { ctrlKey: true }), false)).toEqual({ kind: "undo" });
    expect(commandFor(key("Z", { ctrlKey: true, shiftKey: true }), false)).toEqual({ kind: "redo" });
    expect(commandFor(key("y", { ctrlKey: true }), false)).toEqual({ kind: "redo" });
    expect(commandFor(key("z", { metaKey: true }), false)).toEqual({ kind: "undo" });
    expect(commandFor(key("z", { metaKey: true, shiftKey: true }), false)).toEqual({ kind: "redo" });
    expect(commandFor(key("z", { ctrlKey: true, altKey: true }), false)).toBeNull();
    expect(commandFor(key("z"), false)).toBeNull(); // plain Z is nothing
  });

  it("takes no key while a text field has focus (its own typing and undo win)", () => {
    for (const k of [key("z", { ctrlKey: true }), key("y", { ctrlKey: true }), key("b"), key("["), key("?"), key("Delete")]) {
      expect(commandFor(k, true)).toBeNull();
    }
  });

  it("the help table lists a key for every command kind the mapper returns", () => {
    const listed = SHORTCUTS.flatMap((s) => s.keys).join(" ");
    for (const k of ["B", "S", "I", "R", "O", "M", "L", "[", "]", "Ctrl+Z", "Ctrl+Shift+Z", "Ctrl+Y", "?", "F1", "Delete", "H", "Home", "Esc"]) {
      expect(listed).toContain(k);
    }
  });
});

describe("keep a version and frame the object (issue 12, item 7)", () => {
  it("Ctrl+S and Cmd+S keep a version, in a text field too (never the browser's Save page)", () => {
    expect(commandFor(key("s", { ctrlKey: true }), false)).toEqual({ kind: "keepVersion" });
    expect(commandFor(key("s", { metaKey: true }), true)).toEqual({ kind: "keepVersion" });
    expect(commandFor(key("S", { ctrlKey: true, shiftKey: true }), false)).toBeNull();
  });

  it("F frames the object, and both keys are in the help list", () => {
    expect(commandFor(key("f"), false)).toEqual({ kind: "frame" });
    expect(commandFor(key("f"), true)).toBeNull();
    const listed = SHORTCUTS.flatMap((s) => s.keys);
    expect(listed).toContain("F");
    expect(listed).toContain("Ctrl+S");
  });
});
