// HTTP calls to the engine; every one carries the session token in X-Envpaint-Token.

export type UploadKind = "mesh" | "brdf" | "image" | "plate" | "environment";

export class HttpError extends Error {
  constructor(message: string) {
    super(message);
    this.name = "HttpError";
  }
}

export class Http {
  constructor(private readonly token: string, private readonly base = "") {}

  private headers(extra: Record<string, string> = {}): Record<string, string> {
    return { "X-Envpaint-Token": this.token, ...extra };
  }

  /** POST /api/upload: raw body; resolves to the stored path inside the project folder. */
  async upload(kind: UploadKind, file: File): Promise<string> {
    const url = `${this.base}/api/upload?kind=${kind}&name=${encodeURIComponent(file.name)}`;
    let res: Response;
    try {
      res = await fetch(url, { method: "POST", headers: this.headers({ "Content-Type": "application/octet-stream" }), body: file });
    } catch (err) {
      throw new HttpError(`Upload of ${file.name} failed: ${(err as Error).message}`);
    }
    const body = await readJson(res);
    if (!res.ok || typeof body.path !== "string") {
      throw new HttpError(typeof body.error === "string" ? body.error : `Upload of ${file.name} failed (HTTP ${res.status}).`);
    }
    return body.path;
  }

  /** GET a file (export) as a Blob plus the file name the server suggests. */
  async download(pathAndQuery: string, fallbackName: string): Promise<{ blob: Blob; name: string }> {
    let res: Response;
    try {
      res = await fetch(`${this.base}${pathAndQuery}`, { headers: this.headers() });
    } catch (err) {
      throw new HttpError(`Download failed: ${(err as Error).message}`);
    }
    if (!res.ok) {
      const body = await readJson(res);
      throw new HttpError(typeof body.error === "string" ? body.error : `Download failed (HTTP ${res.status}).`);
    }
    return { blob: await res.blob(), name: fileNameFrom(res.headers.get("Content-Disposition")) ?? fallbackName };
  }
}

async function readJson(res: Response): Promise<Record<string, unknown>> {
  try {
    const body: unknown = await res.json();
    return typeof body === "object" && body !== null ? (body as Record<string, unknown>) : {};
  } catch {
    return {};
  }
}

/** The filename of a Content-Disposition header (plain or RFC 5987 filename*), or null. */
export function fileNameFrom(disposition: string | null): string | null {
  if (!disposition) return null;
  const star = /filename\*\s*=\s*(?:UTF-8'')?([^;]+)/i.exec(disposition);
  if (star) {
    try { return decodeURIComponent(star[1].trim().replace(/^"|"$/g, "")); } catch { /* fall through */ }
  }
  const plain = /filename\s*=\s*("([^"]*)"|[^;]+)/i.exec(disposition);
  if (plain) return (plain[2] ?? plain[1]).trim();
  return null;
}

/** Saves a Blob as a download through a temporary object URL. */
export function saveBlob(blob: Blob, name: string): void {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  a.style.display = "none";
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}
