// Drag and drop onto the page: meshes are uploaded into the scene, photos become the background plate.

import type { App } from "../app";
import { BRDF, isOfType, MESH, PLATE } from "../filetypes";

export type DroppedKind = "mesh" | "plate" | "brdf" | null;

export function kindOf(fileName: string): DroppedKind {
  if (isOfType(fileName, MESH)) return "mesh";
  if (isOfType(fileName, PLATE)) return "plate";
  if (isOfType(fileName, BRDF)) return "brdf";
  return null;
}

export function installDrop(app: App, root: HTMLElement, on: { mesh(f: File): Promise<void>; plate(f: File): Promise<void> }): void {
  let depth = 0;
  const hasFiles = (e: DragEvent) => Array.from(e.dataTransfer?.types ?? []).includes("Files");
  root.addEventListener("dragenter", (e) => { if (hasFiles(e)) { depth++; root.classList.add("dropping"); } });
  root.addEventListener("dragleave", () => { depth = Math.max(0, depth - 1); if (!depth) root.classList.remove("dropping"); });
  root.addEventListener("dragover", (e) => { if (hasFiles(e)) e.preventDefault(); });
  root.addEventListener("drop", (e) => {
    e.preventDefault();
    depth = 0;
    root.classList.remove("dropping");
    for (const f of Array.from(e.dataTransfer?.files ?? [])) {
      const kind = kindOf(f.name);
      if (kind === "mesh") void on.mesh(f);
      else if (kind === "plate") void on.plate(f);
      else if (kind === "brdf") app.messages.error(`${f.name}: a MERL BRDF belongs to an object's material — choose "Measured (MERL)" in the Scene panel and upload it there.`);
      else app.messages.error(`${f.name}: not a file the designer opens (meshes: ${MESH.names}; photos: ${PLATE.names}).`);
    }
  });
}
