// Pure helpers of the motion library: picker entries, BVH upload options, the source skeleton
// placed beside the character, and an import report as table rows.
import type { ImportReport, Motion } from "./api";

/** How a job config names a library motion: shipped by name, uploads and imports as upload:NAME. */
export function motionReference(m: Pick<Motion, "name" | "source">): string {
  return m.source === "shipped" ? m.name : `upload:${m.name}`;
}

export interface MotionOption {
  value: string;
  label: string;
}

export function motionOptions(motions: Motion[]): MotionOption[] {
  return motions.map((m) => ({ value: motionReference(m), label: `${m.source} · ${m.num_frames} frames · ${m.duration.toFixed(2)} s` }));
}

export function isBvh(filename: string): boolean {
  return filename.toLowerCase().endsWith(".bvh");
}

export interface BvhOptions {
  skeleton: string;
  fps: string;
  units: string;
  up: string;
  loop: string;
}

export const BVH_CHOICES = {
  skeleton: ["auto", "cmu", "mixamo", "lafan1", "humanoid"],
  units: ["auto", "m", "cm", "mm", "in"],
  up: ["auto", "x", "y", "z"],
  loop: ["auto", "wrap", "none"],
} as const;

export const BVH_DEFAULTS: BvhOptions = { skeleton: "auto", fps: "30", units: "auto", up: "auto", loop: "auto" };

/** The multipart body of POST /api/motions: the import options only for a BVH file (the API
 * refuses them for a clip file), blank ones left to the API's defaults. */
export function uploadFields(filename: string, name: string, options: BvhOptions): [string, string][] {
  const out: [string, string][] = [];
  if (name.trim()) out.push(["name", name.trim()]);
  if (!isBvh(filename)) return out;
  for (const [k, v] of Object.entries(options)) if (v.trim()) out.push([k, v.trim()]);
  return out;
}

/** Each frame's joints moved by `shift` (m): a second figure drawn beside the first. */
export function shifted(frames: number[][][], shift: [number, number, number]): number[][][] {
  return frames.map((f) => f.map(([x, y, z]) => [x + shift[0], y + shift[1], z + shift[2]]));
}

// the viewer's camera looks from (+1.9, +2.5) in x, z: this is 1 m to its right on screen
export const BESIDE: [number, number, number] = [0.8, 0, -0.6];

export interface ReportRow {
  joint: string;
  error_mean_cm: number | null;
  error_max_cm: number | null;
  hinge_mean_deg: number | null;
  hinge_max_deg: number | null;
}

/** One row per joint that has a position error or a hinge residual, in the report's order. */
export function reportRows(r: ImportReport): ReportRow[] {
  const rows = new Map<string, ReportRow>();
  const row = (joint: string) => {
    if (!rows.has(joint)) rows.set(joint, { joint, error_mean_cm: null, error_max_cm: null, hinge_mean_deg: null, hinge_max_deg: null });
    return rows.get(joint)!;
  };
  for (const [joint, s] of Object.entries(r.position_error_m.per_joint)) {
    Object.assign(row(joint), { error_mean_cm: round(s.mean * 100), error_max_cm: round(s.max * 100) });
  }
  for (const [joint, s] of Object.entries(r.hinge_residual_deg)) {
    Object.assign(row(joint), { hinge_mean_deg: round(s.mean), hinge_max_deg: round(s.max) });
  }
  return [...rows.values()];
}

/** The open-loop PD-tracking check in words: its figures, why it could not run, or that it was off. */
export function pdTrackingText(pd: ImportReport["pd_tracking"]): string {
  if (pd === null) return "not run (the server's motion_check_timeout_s is 0)";
  if ("error" in pd) return `not run: ${pd.error}`;
  return (
    `${pd.time_to_fall_s.toFixed(2)} s to fall (of ${pd.horizon_s} s), fall rate ${pd.fall_rate.toFixed(2)}, ` +
    `pose error ${pd.pose_error_m.toFixed(3)} m, DTW cost ${pd.dtw_cost.toFixed(1)}, over ${pd.episodes} episodes`
  );
}

function round(v: number): number {
  return Math.round(v * 100) / 100;
}
