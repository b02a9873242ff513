import { describe, expect, it } from "vitest";
import { decodeFrame, FrameError } from "../../src/net/frames";

/** Builds a frame byte by byte as docs/protocol.md lays it out (independent of the decoder). */
function frame(header: object, arrays: { offset: number; bytes: Uint8Array }[], total: number): ArrayBuffer {
  const json = new TextEncoder().encode(JSON.stringify(header));
  const buf = new ArrayBuffer(total);
  const view = new DataView(buf);
  view.setUint32(0, json.length, true);
  new Uint8Array(buf).set(json, 4);
  for (const a of arrays) new Uint8Array(buf).set(a.bytes, a.offset);
  return buf;
}

function f32le(values: number[]): Uint8Array {
  const out = new Uint8Array(values.length * 4);
  const dv = new DataView(out.buffer);
  values.forEach((v, k) => dv.setFloat32(4 * k, v, true));
  return out;
}

function u32le(values: number[]): Uint8Array {
  const out = new Uint8Array(values.length * 4);
  const dv = new DataView(out.buffer);
  values.forEach((v, k) => dv.setUint32(4 * k, v, true));
  return out;
}

describe("decodeFrame", () => {
  it("reads the header and each array at its offset, with dtype and shape", () => {
    const coeffs = [0.5, -1.25, 3, 1e-7, 65504, 2.5];
    const indices = [0, 1, 2, 4294967295];
    const header = {
      type: "lighting", revision: 7, seq: 3, preview: false, rotation: [0, 0, 0],
      arrays: { coeffs: { dtype: "float32", shape: [2, 3], offset: 256 }, idx: { dtype: "uint32", shape: [4], offset: 288 } },
    };
    const buf = frame(header, [{ offset: 256, bytes: f32le(coeffs) }, { offset: 288, bytes: u32le(indices) }], 304);
    const { header: h, arrays } = decodeFrame<typeof header>(buf);
    expect(h.type).toBe("lighting");
    expect(h.revision).toBe(7);
    expect(arrays.coeffs.shape).toEqual([2, 3]);
    expect(arrays.coeffs.data).toBeInstanceOf(Float32Array);
    expect(Array.from(arrays.coeffs.data)).toEqual(coeffs.map((v) => Math.fround(v)));
    expect(arrays.idx.data).toBeInstanceOf(Uint32Array);
    expect(Array.from(arrays.idx.data)).toEqual(indices);
  });

  it("decodes uint8, uint16, int32 and empty arrays", () => {
    const header = {
      type: "scene",
      arrays: {
        a: { dtype: "uint8", shape: [3], offset: 256 },
        b: { dtype: "uint16", shape: [2], offset: 264 },
        c: { dtype: "int32", shape: [1], offset: 272 },
        e: { dtype: "float32", shape: [0, 3], offset: 280 },
      },
    };
    const b = new Uint8Array([0x34, 0x12, 0xff, 0xff]);
    const c = new Uint8Array([0xfe, 0xff, 0xff, 0xff]);
    const buf = frame(header, [{ offset: 256, bytes: new Uint8Array([1, 2, 255]) }, { offset: 264, bytes: b }, { offset: 272, bytes: c }], 280);
    const { arrays } = decodeFrame(buf);
    expect(Array.from(arrays.a.data)).toEqual([1, 2, 255]);
    expect(Array.from(arrays.b.data)).toEqual([0x1234, 0xffff]);
    expect(Array.from(arrays.c.data)).toEqual([-2]);
    expect(arrays.e.data.length).toBe(0);
  });

  it("refuses truncated frames, bad offsets and bad headers with a FrameError", () => {
    const ok = { type: "x", arrays: { a: { dtype: "float32", shape: [4], offset: 128 } } };
    expect(() => decodeFrame(frame(ok, [], 136))).toThrow(/past the frame/);
    expect(decodeFrame(frame(ok, [], 144)).arrays.a.data.length).toBe(4);
    expect(() => decodeFrame(frame({ type: "x", arrays: { a: { dtype: "float32", shape: [1], offset: 124 } } }, [], 160))).toThrow(/multiple of 8/);
    expect(() => decodeFrame(frame({ type: "x", arrays: { a: { dtype: "float64", shape: [1], offset: 128 } } }, [], 160))).toThrow(/dtype/);
    expect(() => decodeFrame(frame({ type: "x", arrays: { a: { dtype: "float32", shape: [1], offset: 8 } } }, [], 160))).toThrow(/overlaps the header/);
    expect(() => decodeFrame(new ArrayBuffer(2))).toThrow(FrameError);
    const tooLong = new ArrayBuffer(16);
    new DataView(tooLong).setUint32(0, 100, true);
    expect(() => decodeFrame(tooLong)).toThrow(/header length 100/);
    const notJson = new ArrayBuffer(16);
    new DataView(notJson).setUint32(0, 3, true);
    new Uint8Array(notJson).set([0x7b, 0x7b, 0x7b], 4);
    expect(() => decodeFrame(notJson)).toThrow(/not UTF-8 JSON/);
  });
});
