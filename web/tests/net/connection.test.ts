import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { backoffMs, Connection, RequestError, socketUrl, tokenFromSearch, versionMismatch, type ConnectionStatus } from "../../src/net/connection";
import { PROTOCOL_VERSION, type ServerMessage } from "../../src/protocol.gen";

/** A stand-in WebSocket: records what the client sends, lets the test play the server. */
class FakeSocket {
  static OPEN = 1;
  static all: FakeSocket[] = [];
  readyState = 0;
  binaryType = "blob";
  sent: Record<string, unknown>[] = [];
  onopen: (() => void) | null = null;
  onmessage: ((ev: { data: unknown }) => void) | null = null;
  onclose: ((ev: { code: number; reason: string }) => void) | null = null;
  constructor(readonly url: string) { FakeSocket.all.push(this); }
  send(text: string) { this.sent.push(JSON.parse(text)); }
  close() { this.readyState = 3; this.onclose?.({ code: 1000, reason: "" }); }
  open() { this.readyState = 1; this.onopen?.(); }
  receive(msg: object | ArrayBuffer) { this.onmessage?.({ data: msg instanceof ArrayBuffer ? msg : JSON.stringify(msg) }); }
  drop() { this.readyState = 3; this.onclose?.({ code: 1006, reason: "" }); }
}

describe("Connection", () => {
  let received: ServerMessage[];
  let statuses: ConnectionStatus[];
  let bad: string[];
  let conn: Connection;

  beforeEach(() => {
    vi.useFakeTimers();
    FakeSocket.all = [];
    (globalThis as unknown as { WebSocket: unknown }).WebSocket = FakeSocket;
    received = []; statuses = []; bad = [];
    conn = new Connection("ws://127.0.0.1:1/ws?token=t", {
      onMessage: (m) => received.push(m), onStatus: (s) => statuses.push(s), onBadFrame: (m) => bad.push(m),
    });
    conn.start();
  });

  afterEach(() => { vi.useRealTimers(); });

  it("says hello on open and numbers every message", () => {
    const ws = FakeSocket.all[0];
    expect(ws.binaryType).toBe("arraybuffer");
    ws.open();
    expect(ws.sent[0]).toEqual({ type: "hello", seq: 1, protocol: PROTOCOL_VERSION });
    expect(conn.send({ type: "undo" })).toBe(2);
    expect(ws.sent[1]).toEqual({ type: "undo", seq: 2 });
    expect(conn.typeOf(2)).toBe("undo");
    expect(statuses).toEqual(["connecting", "open"]);
  });

  it("a welcome of this protocol version passes; another one is said once and stops the connection", async () => {
    const ws = FakeSocket.all[0];
    ws.open();
    ws.receive({ type: "welcome", seq: 1, protocol: PROTOCOL_VERSION });
    expect(bad).toEqual([]);
    const pending = conn.request({ type: "undo" });
    ws.receive({ type: "welcome", seq: 1, protocol: PROTOCOL_VERSION + 1 });
    await expect(pending.reply).rejects.toThrow(/reload the page/);
    ws.receive({ type: "error", seq: 1, message: "this page speaks protocol 1 ..." });
    expect(bad).toEqual([versionMismatch(PROTOCOL_VERSION + 1)]);
    expect(received).toEqual([]); // neither welcome nor what follows reaches the app
    vi.advanceTimersByTime(60_000);
    expect(FakeSocket.all.length).toBe(1); // no reconnection
  });

  it("a request resolves on its ack and rejects on its error; others pass through", async () => {
    const ws = FakeSocket.all[0];
    ws.open();
    const a = conn.request({ type: "project.save", name: "x" });
    const b = conn.request({ type: "project.open", name: "y" });
    ws.receive({ type: "error", seq: b.seq, message: "y.json: no such project" });
    ws.receive({ type: "ack", seq: a.seq, revision: 4 });
    await expect(a.reply).resolves.toEqual({ type: "ack", seq: a.seq, revision: 4 });
    const err = await b.reply.catch((e: RequestError) => e);
    expect(err).toBeInstanceOf(RequestError);
    expect((err as RequestError).message).toBe("y.json: no such project");
    expect((err as RequestError).reply?.seq).toBe(b.seq);
    expect(received.map((m) => m.type)).toEqual(["error", "ack"]); // every message still reaches the page
  });

  it("refuses to send while disconnected, and fails pending requests when the socket drops", async () => {
    expect(conn.send({ type: "undo" })).toBe(-1);
    await expect(conn.request({ type: "undo" }).reply).rejects.toThrow(/Not connected/);
    const ws = FakeSocket.all[0];
    ws.open();
    const r = conn.request({ type: "undo" });
    ws.drop();
    await expect(r.reply).rejects.toThrow(/lost/);
  });

  it("reconnects with backoff and says hello again", () => {
    FakeSocket.all[0].open();
    FakeSocket.all[0].drop();
    expect(statuses.at(-1)).toBe("reconnecting");
    vi.advanceTimersByTime(249);
    expect(FakeSocket.all.length).toBe(1);
    vi.advanceTimersByTime(1);
    expect(FakeSocket.all.length).toBe(2);
    FakeSocket.all[1].drop(); // never opened: the next wait doubles
    vi.advanceTimersByTime(499);
    expect(FakeSocket.all.length).toBe(2);
    vi.advanceTimersByTime(1);
    const ws = FakeSocket.all[2];
    ws.open();
    expect(ws.sent[0].type).toBe("hello");
    expect(conn.attempts).toBe(0);
  });

  it("reports an undecodable binary frame instead of throwing", () => {
    FakeSocket.all[0].open();
    FakeSocket.all[0].receive(new ArrayBuffer(2));
    expect(bad[0]).toMatch(/binary frame/);
    expect(received).toEqual([]);
  });

  it("stop() ends reconnection", () => {
    FakeSocket.all[0].open();
    conn.stop();
    vi.advanceTimersByTime(60_000);
    expect(FakeSocket.all.length).toBe(1);
  });
});

describe("connection helpers", () => {
  it("reads the token and builds the socket URL", () => {
    expect(tokenFromSearch("?token=abc_12-3&x=1")).toBe("abc_12-3");
    expect(tokenFromSearch("")).toBe("");
    expect(socketUrl({ protocol: "http:", host: "127.0.0.1:8765" }, "t k")).toBe("ws://127.0.0.1:8765/ws?token=t%20k");
  });

  it("backs off from 250 ms, doubling, up to 5 s", () => {
    expect([0, 1, 2, 3, 4, 5, 10].map(backoffMs)).toEqual([250, 500, 1000, 2000, 4000, 5000, 5000]);
  });
});
