// The scene frame's PRT data (envpaint/viewport/payload.py) and the textures made from it.

import * as THREE from "three";

/** An array as the frame decoder hands it over: a typed array, or {data} with its shape. */
export type ArrayInput = ArrayBufferView | { data: ArrayBufferView };

// The scene frame's metadata, as protocol.schema.json defines it (PrtMeta and its parts).
export type { PrtBrdf, PrtGlossyObject, PrtLevel, PrtMeta, PrtObjectMeta } from "../protocol.gen";

export function arrayView(a: ArrayInput): ArrayBufferView {
  return ArrayBuffer.isView(a) ? a : a.data;
}

export function dataTexture(data: ArrayBufferView, width: number, height: number, format: THREE.PixelFormat,
  type: THREE.TextureDataType, internal?: THREE.PixelFormatGPU): THREE.DataTexture {
  const tex = new THREE.DataTexture(data as Float32Array | Uint16Array, width, height, format, type);
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.flipY = false;
  if (internal) tex.internalFormat = internal;
  tex.needsUpdate = true;
  return tex;
}

/** An RGBA32F volume (depth, height, width, 4), read with texelFetch only. */
export function floatVolume(data: Float32Array, [depth, height, width]: number[]): THREE.Data3DTexture {
  if (data.length !== depth * height * width * 4) throw new Error(`PRT: a volume of ${data.length} floats is not ${depth}x${height}x${width}x4`);
  const tex = new THREE.Data3DTexture(data, width, height, depth);
  tex.format = THREE.RGBAFormat;
  tex.type = THREE.FloatType;
  tex.minFilter = tex.magFilter = THREE.NearestFilter;
  tex.generateMipmaps = false;
  tex.unpackAlignment = 1;
  tex.needsUpdate = true;
  return tex;
}
