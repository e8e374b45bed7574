// The REST API, with the bearer token the user pasted (kept in localStorage).

const TOKEN_KEY = "mimiclab.token";

export interface Job {
  id: number;
  kind: string;
  name: string | null;
  state: string;
  cancel_requested: boolean;
  attempts: number;
  max_attempts: number;
  worker_id: string | null;
  progress: { done: number | null; total: number | null; unit: string | null };
  checkpoint_step: number | null;
  error: string | null;
  config: Record<string, unknown>;
  created_at: string;
  started_at: string | null;
  finished_at: string | null;
  run_s: number | null;
  events?: { id: number; at: string; type: string; attempt: number; message: string }[];
}

export interface Series {
  name: string;
  count: number;
  downsampled: boolean;
  step: number[];
  value: number[];
  min: number[];
  max: number[];
}

export interface Clip {
  id: string;
  name: string;
  size: number;
  video_url: string;
  poster_url: string | null;
}

export interface MetricEvent {
  name: string;
  step: number;
  wall_time: number;
  value: number;
}

export class Unauthorized extends Error {}

export function token(): string | null {
  return localStorage.getItem(TOKEN_KEY);
}

export function setToken(value: string | null): void {
  if (value) localStorage.setItem(TOKEN_KEY, value);
  else localStorage.removeItem(TOKEN_KEY);
}

async function request(path: string, init: RequestInit = {}): Promise<Response> {
  const headers = new Headers(init.headers);
  const t = token();
  if (t) headers.set("Authorization", `Bearer ${t}`);
  const r = await fetch(path, { ...init, headers });
  if (r.status === 401) throw new Unauthorized("the API refused the token");
  if (!r.ok) throw new Error(`${path}: ${r.status} ${await r.text()}`);
  return r;
}

export async function get<T>(path: string): Promise<T> {
  return (await request(path)).json() as Promise<T>;
}

export async function post<T>(path: string, body: unknown = {}): Promise<T> {
  const r = await request(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
  return r.json() as Promise<T>;
}

/** An object URL for a protected binary (a <video> cannot send the Authorization header). */
export async function blobUrl(path: string): Promise<string> {
  return URL.createObjectURL(await (await request(path)).blob());
}

/**
 * Follow a job's Server-Sent Events over fetch (EventSource cannot send headers).
 * Reconnects with Last-Event-ID, so every metric row arrives exactly once.
 */
export function follow(
  jobId: number,
  onMetric: (m: MetricEvent) => void,
  onState: (state: string) => void,
): () => void {
  const abort = new AbortController();
  let lastId: string | null = null;
  let ended = false;

  async function once(): Promise<void> {
    const headers: Record<string, string> = {};
    if (lastId) headers["Last-Event-ID"] = lastId;
    const r = await request(`/api/jobs/${jobId}/metrics/stream`, { headers, signal: abort.signal });
    const reader = r.body!.pipeThrough(new TextDecoderStream()).getReader();
    let buffer = "";
    for (;;) {
      const { value, done } = await reader.read();
      if (done) return;
      buffer += value;
      let cut: number;
      while ((cut = buffer.indexOf("\n\n")) >= 0) {
        const block = buffer.slice(0, cut);
        buffer = buffer.slice(cut + 2);
        let event = "message";
        let data = "";
        for (const line of block.split("\n")) {
          if (line.startsWith("event:")) event = line.slice(6).trim();
          else if (line.startsWith("data:")) data += line.slice(5).trim();
          else if (line.startsWith("id:")) lastId = line.slice(3).trim();
        }
        if (!data) continue;
        const parsed = JSON.parse(data);
        if (event === "metric") onMetric(parsed as MetricEvent);
        else if (event === "state") onState(parsed.state);
        else if (event === "end") ended = true;
      }
    }
  }

  (async () => {
    while (!ended && !abort.signal.aborted) {
      try {
        await once();
      } catch (e) {
        if (abort.signal.aborted || e instanceof Unauthorized) return;
      }
      if (!ended) await new Promise((ok) => setTimeout(ok, 2000));
    }
  })();
  return () => abort.abort();
}
