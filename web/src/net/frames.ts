// Binary frames (docs/protocol.md): u32 LE header length H, H bytes of UTF-8 JSON,
// zero padding to 8, then each array at its byte offset (8-aligned), little-endian, C order.

import type { ArrayInfo, Arrays } from "../protocol.gen";

export type TypedArray = Float32Array | Uint32Array | Int32Array | Uint16Array | Uint8Array;

/** One decoded array: a typed view on the frame's buffer, with its shape. */
export interface DecodedArray {
  dtype: ArrayInfo["dtype"];
  shape: number[];
  data: TypedArray;
}

export type DecodedArrays = Record<string, DecodedArray>;

export interface DecodedFrame<H = Record<string, unknown>> {
  header: H;
  arrays: DecodedArrays;
}

export class FrameError extends Error {
  constructor(message: string) {
    super(`binary frame: ${message}`);
    this.name = "FrameError";
  }
}

const CTORS = {
  float32: Float32Array,
  uint32: Uint32Array,
  int32: Int32Array,
  uint16: Uint16Array,
  uint8: Uint8Array,
} as const;

// Typed arrays use the platform's byte order; every browser platform envpaint targets is little-endian.
const LITTLE_ENDIAN = new Uint8Array(new Uint16Array([1]).buffer)[0] === 1;

/** Decodes one binary frame. The arrays are views on `buffer` (no copy). */
export function decodeFrame<H = Record<string, unknown>>(buffer: ArrayBuffer): DecodedFrame<H> {
  if (!LITTLE_ENDIAN) throw new FrameError("this platform is big-endian; frames are little-endian");
  if (buffer.byteLength < 4) throw new FrameError(`too short (${buffer.byteLength} bytes)`);
  const headerLength = new DataView(buffer).getUint32(0, true);
  if (4 + headerLength > buffer.byteLength) {
    throw new FrameError(`header length ${headerLength} runs past the frame (${buffer.byteLength} bytes)`);
  }
  let header: unknown;
  try {
    header = JSON.parse(new TextDecoder("utf-8", { fatal: true }).decode(new Uint8Array(buffer, 4, headerLength)));
  } catch (err) {
    throw new FrameError(`header is not UTF-8 JSON (${(err as Error).message})`);
  }
  if (typeof header !== "object" || header === null || Array.isArray(header)) {
    throw new FrameError("header is not a JSON object");
  }
  const infos = (header as { arrays?: Arrays }).arrays ?? {};
  const arrays: DecodedArrays = {};
  for (const [name, info] of Object.entries(infos)) {
    arrays[name] = decodeArray(buffer, name, info, 4 + headerLength);
  }
  return { header: header as H, arrays };
}

function decodeArray(buffer: ArrayBuffer, name: string, info: ArrayInfo, headerEnd: number): DecodedArray {
  const Ctor = CTORS[info.dtype];
  if (!Ctor) throw new FrameError(`array "${name}": unknown dtype "${String(info.dtype)}"`);
  if (!Array.isArray(info.shape) || info.shape.some((n) => !Number.isInteger(n) || n < 0)) {
    throw new FrameError(`array "${name}": bad shape ${JSON.stringify(info.shape)}`);
  }
  if (!Number.isInteger(info.offset) || info.offset < 0 || info.offset % 8 !== 0) {
    throw new FrameError(`array "${name}": offset ${info.offset} is not a multiple of 8`);
  }
  if (info.offset < headerEnd) throw new FrameError(`array "${name}" at offset ${info.offset} overlaps the header (which ends at ${headerEnd})`);
  const count = info.shape.reduce((a, b) => a * b, 1);
  const end = info.offset + count * Ctor.BYTES_PER_ELEMENT;
  if (end > buffer.byteLength) {
    throw new FrameError(`array "${name}" (${info.dtype} ${JSON.stringify(info.shape)}) ends at byte ${end}, past the frame (${buffer.byteLength} bytes)`);
  }
  return { dtype: info.dtype, shape: [...info.shape], data: new Ctor(buffer, info.offset, count) };
}
