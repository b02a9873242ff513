// The files envpaint reads, by kind: the engine's one table (envpaint/data/filetypes.json),
// which the server's uploads and the engine's loaders read too.

import table from "../../envpaint/data/filetypes.json";

export interface FileType {
  what: string;
  /** The formats, for messages ("OBJ, PLY, STL, glTF/GLB, OFF"). */
  names: string;
  /** Lower-case endings with their dot; a name matches in any case. */
  endings: string[];
}

export const MESH: FileType = table.mesh;
export const PLATE: FileType = table.plate;
export const BRDF: FileType = table.brdf;
export const ENVIRONMENT: FileType = table.environment;

/** The ending of a file name, lower case with its dot ("" without one). */
export function endingOf(name: string): string {
  const dot = name.lastIndexOf(".");
  return dot < 0 ? "" : name.slice(dot).toLowerCase();
}

/** True when `name` ends in one of the type's endings. */
export function isOfType(name: string, type: FileType): boolean {
  return type.endings.includes(endingOf(name));
}

/** The input's accept attribute for a type. */
export function acceptOf(type: FileType): string {
  return type.endings.join(",");
}
