// The WebSocket to the engine: hello on every (re)connect (with the protocol version, which the
// server's welcome must match), binary frame decoding, seq numbering, requests that resolve on
// their ack, and reconnection with exponential backoff.

import { PRECOMPUTING, PROTOCOL_VERSION } from "../protocol.gen";
import type { ClientMessage, ServerMessage, Ack, ProjectListing, ErrorMessage } from "../protocol.gen";
import { decodeFrame, type DecodedArrays } from "./frames";

/** A client message without its seq (the connection numbers it). */
export type Outgoing = ClientMessage extends infer T ? (T extends unknown ? Omit<T, "seq"> : never) : never;

/** The one-line message shown when the server speaks another protocol version than this page. */
export function versionMismatch(server: number): string {
  return `This page (protocol ${PROTOCOL_VERSION}) does not match the envpaint server (protocol ${server}): reload the page; if that does not help, rebuild it with ./run.`;
}

export type ConnectionStatus = "connecting" | "open" | "reconnecting";

export interface ConnectionHandlers {
  onMessage(msg: ServerMessage, arrays: DecodedArrays | null): void;
  onStatus(status: ConnectionStatus, detail: string): void;
  /** A frame the client could not decode, or a server of another protocol version: shown to the user. */
  onBadFrame(message: string): void;
}

export class RequestError extends Error {
  constructor(message: string, readonly reply: ErrorMessage | null) {
    super(message);
    this.name = "RequestError";
  }
}

interface Pending {
  resolve(reply: Ack | ProjectListing): void;
  reject(err: RequestError): void;
}

/** Backoff before reconnection attempt `attempt` (0-based): 250 ms doubling, capped at 5 s. */
export function backoffMs(attempt: number): number {
  return Math.min(5000, 250 * Math.pow(2, attempt));
}

export function tokenFromSearch(search: string): string {
  return new URLSearchParams(search).get("token") ?? "";
}

export function socketUrl(loc: { protocol: string; host: string }, token: string): string {
  const scheme = loc.protocol === "https:" ? "wss:" : "ws:";
  return `${scheme}//${loc.host}/ws?token=${encodeURIComponent(token)}`;
}

export class Connection {
  private ws: WebSocket | null = null;
  private seq = 0;
  private attempt = 0;
  private timer: ReturnType<typeof setTimeout> | null = null;
  private pending = new Map<number, Pending>();
  private sentTypes = new Map<number, string>();
  private confirmable = new Map<number, Outgoing>();
  private closed = false;
  status: ConnectionStatus = "connecting";

  constructor(private readonly url: string, private readonly handlers: ConnectionHandlers) {}

  start(): void {
    this.closed = false;
    this.open();
  }

  stop(): void {
    this.closed = true;
    if (this.timer) clearTimeout(this.timer);
    this.ws?.close();
  }

  /** Failed attempts since the connection was last open. */
  get attempts(): number {
    return this.attempt;
  }

  get isOpen(): boolean {
    return this.ws !== null && this.ws.readyState === WebSocket.OPEN;
  }

  /** Sends a message, numbered; returns its seq, or -1 when not connected (the message is dropped). */
  send(msg: Outgoing): number {
    if (!this.isOpen) return -1;
    const seq = ++this.seq;
    this.ws!.send(JSON.stringify({ ...msg, seq }));
    this.sentTypes.set(seq, msg.type);
    if (this.sentTypes.size > 512) this.sentTypes.delete(this.sentTypes.keys().next().value!);
    if (PRECOMPUTING.includes(msg.type)) {
      this.confirmable.set(seq, msg);
      if (this.confirmable.size > 16) this.confirmable.delete(this.confirmable.keys().next().value!);
    }
    return seq;
  }

  /** A recent request the server may ask to confirm (scene.set, project.open, ...), by seq. */
  confirmableMessage(seq: number): Outgoing | undefined {
    return this.confirmable.get(seq);
  }

  /** The type of a recent message this client sent, by seq. */
  typeOf(seq: number): string | undefined {
    return this.sentTypes.get(seq);
  }

  /** Sends and waits for the ack (or project.listing) with the same seq; an error reply rejects. */
  request<T extends Ack | ProjectListing = Ack>(msg: Outgoing): { seq: number; reply: Promise<T> } {
    const seq = this.send(msg);
    if (seq < 0) {
      return { seq, reply: Promise.reject(new RequestError("Not connected to the envpaint engine; try again once it reconnects.", null)) };
    }
    const reply = new Promise<T>((resolve, reject) => {
      this.pending.set(seq, { resolve: resolve as Pending["resolve"], reject });
    });
    return { seq, reply };
  }

  private open(): void {
    this.setStatus(this.attempt === 0 ? "connecting" : "reconnecting", "");
    let ws: WebSocket;
    try {
      ws = new WebSocket(this.url);
    } catch (err) {
      this.scheduleReconnect(String(err));
      return;
    }
    ws.binaryType = "arraybuffer";
    this.ws = ws;
    ws.onopen = () => {
      performance.mark("envpaint:socket-open");
      this.attempt = 0;
      this.setStatus("open", "");
      this.send({ type: "hello", protocol: PROTOCOL_VERSION });
    };
    ws.onmessage = (ev) => { if (this.ws === ws) this.receive(ev.data); };
    ws.onclose = (ev) => {
      if (this.ws !== ws) return;
      this.ws = null;
      this.failPending("The connection to the envpaint engine was lost before it answered.");
      if (!this.closed) this.scheduleReconnect(ev.reason || `code ${ev.code}`);
    };
  }

  private scheduleReconnect(detail: string): void {
    const wait = backoffMs(this.attempt++);
    this.setStatus("reconnecting", detail);
    this.timer = setTimeout(() => this.open(), wait);
  }

  private setStatus(status: ConnectionStatus, detail: string): void {
    this.status = status;
    this.handlers.onStatus(status, detail);
  }

  /** A server of another protocol version: say so once, and stop (reconnecting would not help). */
  private mismatch(server: number): void {
    const ws = this.ws;
    this.ws = null; // what this socket still brings is ignored
    this.stop();
    ws?.close();
    this.failPending(versionMismatch(server));
    this.handlers.onBadFrame(versionMismatch(server));
  }

  private failPending(message: string): void {
    for (const p of this.pending.values()) p.reject(new RequestError(message, null));
    this.pending.clear();
  }

  private receive(data: unknown): void {
    let msg: ServerMessage;
    let arrays: DecodedArrays | null = null;
    try {
      if (typeof data === "string") {
        msg = JSON.parse(data) as ServerMessage;
      } else if (data instanceof ArrayBuffer) {
        const frame = decodeFrame<ServerMessage>(data);
        msg = frame.header;
        arrays = frame.arrays;
      } else {
        throw new Error("unexpected frame kind");
      }
    } catch (err) {
      this.handlers.onBadFrame((err as Error).message);
      return;
    }
    const kind: string = msg.type;
    if (msg.type === "welcome") {
      if (msg.protocol !== PROTOCOL_VERSION) this.mismatch(msg.protocol);
      return;
    }
    if (kind === "ack" || kind === "project.listing" || kind === "history.listing" || kind === "confirm") {
      const seq = (msg as { seq: number }).seq;
      const p = this.pending.get(seq);
      if (p) { this.pending.delete(seq); p.resolve(msg as Ack); }
    } else if (msg.type === "error" && msg.seq !== undefined) {
      const p = this.pending.get(msg.seq);
      if (p) { this.pending.delete(msg.seq); p.reject(new RequestError(msg.message, msg)); }
    }
    this.handlers.onMessage(msg, arrays);
  }
}
