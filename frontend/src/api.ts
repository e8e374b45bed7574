// The REST API with the bearer token the user signed in with (kept in localStorage, sent only
// in the Authorization header: never in a URL the server would log).

import { SseParser } from "./sse";
import type { components } from "./api-types";
import type { Point, Series } from "./series";

// The API's response types are generated from its OpenAPI document into api-types.ts (`make
// api-types`; tests/backend/test_api_types.py fails when they drift). The interfaces written out
// below describe what the API leaves untyped: reports, sidecars and records it passes through.
type Schemas = components["schemas"];

const TOKEN_KEY = "mimiclab.token";

export type Progress = Schemas["Progress"];

export type JobEvent = Schemas["JobEventOut"];

export type Job = Schemas["JobDetail"];

export type JobRow = Schemas["JobRow"];

export type JobTable = Schemas["JobTable"];

export type Kind = Schemas["KindOut"];

export type Clip = Schemas["ClipOut"];

export type Checkpoint = Schemas["CheckpointOut"];

export type MetricName = Schemas["MetricNameOut"];

export type EvalRecord = Schemas["EvalRecord"];

/** A controller shipped in policies/ (GET /api/policies): name it as `reference` (policy:NAME). */
export interface ShippedPolicy {
  name: string;
  reference: string;
  env_id: string | null;
  problem: string | null;
}

export type Motion = Schemas["MotionOut"];

export interface Stats {
  mean: number;
  max: number;
}

/** The open-loop PD-tracking check of an imported clip (mimic/envs/pd_tracking.py). */
export interface PdTracking {
  episodes: number;
  horizon_s: number;
  time_to_fall_s: number;
  fall_rate: number;
  pose_error_m: number;
  dtw_cost: number;
}

/** A BVH import's quality report (mimic/motion/bvh_import.py); pd_tracking: backend/pd_check.py. */
export interface ImportReport {
  source: { file: string; frames: number; frame_time_s: number; joints: number; skeleton_map: string; units: string; up: string; scale: number };
  clip: { frames: number; frame_time_s: number; duration_s: number; loop: string; loop_detected: string; first_last_mean_rotation_deg: number };
  position_error_m: Stats & { per_joint: Record<string, Stats> };
  feet_before_cleanup: FootReport;
  feet: FootReport;
  hinge_residual_deg: Record<string, Stats>;
  max_middle_hinge: { deg: number; joint: string | null; frame: number | null };
  pd_tracking: PdTracking | { error: string } | null;
}

export interface FootReport {
  skate_cm_per_frame: Stats;
  contact_frames: { right: number; left: number };
  penetration_cm: number;
  frames_below_ground: number;
}

/** Joint positions of a figure over time: [frame][joint] = x, y, z (y up) and each joint's parent. */
export interface Figure {
  joint_names: string[];
  parents: number[];
  frames: number[][][];
}

export interface MotionDetail extends Motion, Figure {
  fps: number;
  import_report: ImportReport | null;
  /** an imported BVH's source joints at the instants of `frames` */
  source_skeleton: Figure | null;
}

export type Worker = Schemas["WorkerOut"];

export type Experiment = Schemas["ExperimentOut"];

export class Unauthorized extends Error {}

/** A refused request: its status and the API's `detail` (a 422's list of field errors). */
export class ApiError extends Error {
  constructor(public status: number, public detail: unknown) {
    super(typeof detail === "string" ? detail : JSON.stringify(detail));
  }
}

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
  if (!r.ok) {
    const text = await r.text();
    let detail: unknown = text;
    try {
      detail = JSON.parse(text).detail ?? text;
    } catch {
      /* plain text */
    }
    throw new ApiError(r.status, detail);
  }
  return r;
}

export async function get<T>(path: string, signal?: AbortSignal): Promise<T> {
  return (await request(path, { signal })).json() as Promise<T>;
}

export async function getText(path: string): Promise<string> {
  return (await request(path)).text();
}

export async function post<T>(path: string, body: unknown = {}): Promise<T> {
  const r = await request(path, {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify(body),
  });
  return r.json() as Promise<T>;
}

/** A sign-in link's one-time code for a token of this browser (401 when used or expired). */
export async function exchangeCode(code: string): Promise<string> {
  const r = await fetch("/api/auth/exchange", {
    method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ code }),
  });
  if (r.status === 401) throw new Unauthorized("the sign-in code was used already or has expired");
  if (!r.ok) throw new ApiError(r.status, await r.text());
  return ((await r.json()) as { token: string }).token;
}

export async function postForm<T>(path: string, form: FormData): Promise<T> {
  return (await request(path, { method: "POST", body: form })).json() as Promise<T>;
}

/** An object URL of a protected file (video, poster, checkpoint): media elements and links
 * cannot send the Authorization header themselves. */
export async function blobUrl(path: string): Promise<string> {
  return URL.createObjectURL(await (await request(path)).blob());
}

export async function download(path: string, filename: string): Promise<void> {
  const url = await blobUrl(path);
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  a.click();
  setTimeout(() => URL.revokeObjectURL(url), 10_000);
}

/** The job's metric names (the API reads them off the rollups: cheap however long the run). */
export async function seriesNames(jobId: number): Promise<string[]> {
  return (await get<{ name: string }[]>(`/api/jobs/${jobId}/metric-names`)).map((m) => m.name);
}

/** The named series at most maxPoints each, asked for in parallel batches (the API takes up to
 * 100 names a request; smaller batches let the server read them side by side). */
export async function metrics(jobId: number, names: string[], maxPoints: number): Promise<Series[]> {
  const batches: string[][] = [];
  for (let i = 0; i < names.length; i += 8) batches.push(names.slice(i, i + 8));
  const parts = await Promise.all(
    batches.map((b) => {
      const q = new URLSearchParams({ max_points: String(maxPoints), names: b.join(",") });
      return get<{ series: Series[] }>(`/api/jobs/${jobId}/metrics?${q}`);
    }),
  );
  return parts.flatMap((p) => p.series);
}

export interface StreamHandlers {
  metric: (p: Point, id: number) => void;
  state?: (state: string) => void;
  end?: () => void;
}

/** Follow a job's metrics live (SSE over fetch), from row id `after`; reconnects with
 * Last-Event-ID until the job ends or `signal` aborts. */
export async function follow(jobId: number, after: number, h: StreamHandlers, signal: AbortSignal): Promise<void> {
  let last = after;
  while (!signal.aborted) {
    try {
      const r = await request(`/api/jobs/${jobId}/metrics/stream?after=${last}`, { signal });
      const reader = r.body!.pipeThrough(new TextDecoderStream()).getReader();
      const parser = new SseParser();
      for (;;) {
        const { value, done } = await reader.read();
        if (done) break;
        for (const ev of parser.feed(value)) {
          if (ev.event === "metric") {
            last = Number(ev.id);
            h.metric(JSON.parse(ev.data) as Point, last);
          } else if (ev.event === "state") h.state?.(JSON.parse(ev.data).state);
          else if (ev.event === "end") {
            h.end?.();
            return;
          }
        }
      }
    } catch (e) {
      if (signal.aborted || e instanceof Unauthorized) return;
    }
    await new Promise((res) => setTimeout(res, 2000));
  }
}

export type PolicyFigures = Schemas["PolicyFigures"];

/** A policy of policies/ as the Policies page lists it: its sidecar, figures and newest clip. */
export interface PolicyListing extends ShippedPolicy {
  size_bytes: number;
  metadata: Record<string, any> | null;
  figures: PolicyFigures;
  clip: Clip | null;
}

export type SweepTrial = Schemas["SweepTrialOut"];

export interface SweepSummary {
  id: number;
  name: string | null;
  kind: string;
  state: string;
  experiment_id: number | null;
  trials_total: number;
  trials: Record<string, number>;
  objective: { metric: string; mode: string; direction: string };
  best: SweepTrial | null;
  created_at: string;
  finished_at: string | null;
}

export interface SweepDetail extends SweepSummary {
  spec: Record<string, any>;
  base_config: Record<string, any>;
  trial_list: SweepTrial[];
  importances: Record<string, number>;
}

export type GroupCurve = Schemas["GroupCurve"];
