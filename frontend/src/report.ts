// An evaluation record (eval/<name>.json of any job kind) split into what a report draws:
// scalar facts, mean/std/min/max summaries, histograms ({counts, edges}), curves (lists of
// numbers) and tables (lists of flat records).

export type Block =
  | { type: "scalars"; rows: [string, string | number | boolean][] }
  | { type: "stats"; rows: { key: string; mean: number; std?: number; min?: number; max?: number }[] }
  | { type: "histogram"; key: string; counts: number[]; edges: number[] }
  | { type: "curve"; key: string; values: number[] }
  | { type: "table"; key: string; columns: string[]; rows: Record<string, unknown>[] };

const isNum = (v: unknown): v is number => typeof v === "number" && Number.isFinite(v);
const isObj = (v: unknown): v is Record<string, unknown> => v !== null && typeof v === "object" && !Array.isArray(v);

/** A stored evaluation trajectory (eval record key `trajectory`): joint positions of the
 * simulated character per frame ([frame][joint] = x, y, z, y up), their parents, the frame rate
 * and optionally the reference motion's positions at the same frames. */
export interface Trajectory {
  fps: number;
  parents: number[];
  frames: number[][][];
  reference?: number[][][];
}

export function trajectoryOf(record: Record<string, unknown>): Trajectory | null {
  const t = record.trajectory as Partial<Trajectory> | undefined;
  if (!t || !isNum(t.fps) || !Array.isArray(t.parents) || !Array.isArray(t.frames) || t.frames.length === 0) return null;
  const joints = t.parents.length;
  const ok = (f: unknown) => Array.isArray(f) && f.length === joints && f.every((p) => Array.isArray(p) && p.length === 3);
  if (!t.frames.every(ok)) return null;
  const reference = Array.isArray(t.reference) && t.reference.length && t.reference.every(ok) ? t.reference : undefined;
  return { fps: t.fps, parents: t.parents, frames: t.frames, reference };
}

export function describeRecord(record: Record<string, unknown>, prefix = ""): Block[] {
  const scalars: [string, string | number | boolean][] = [];
  const stats: { key: string; mean: number; std?: number; min?: number; max?: number }[] = [];
  const rest: Block[] = [];
  for (const [k, v] of Object.entries(record)) {
    if (!prefix && k === "trajectory") continue; // played in the 3D viewer instead
    const key = prefix + k;
    if (isNum(v) || typeof v === "string" || typeof v === "boolean") scalars.push([key, v]);
    else if (isObj(v) && isNum(v.mean)) {
      stats.push({ key, mean: v.mean, std: isNum(v.std) ? v.std : undefined, min: isNum(v.min) ? v.min : undefined, max: isNum(v.max) ? v.max : undefined });
    } else if (isObj(v) && Array.isArray(v.counts) && Array.isArray(v.edges) && v.edges.length === v.counts.length + 1) {
      rest.push({ type: "histogram", key, counts: v.counts as number[], edges: v.edges as number[] });
    } else if (Array.isArray(v) && v.length > 1 && v.every(isNum)) {
      rest.push({ type: "curve", key, values: v });
    } else if (Array.isArray(v) && v.length > 0 && v.every(isObj)) {
      const columns = [...new Set(v.flatMap((r) => Object.keys(r).filter((c) => !isObj(r[c]) && !Array.isArray(r[c]))))];
      if (columns.length) rest.push({ type: "table", key, columns, rows: v });
    } else if (isObj(v)) {
      rest.push(...describeRecord(v, `${key}.`));
    }
  }
  const out: Block[] = [];
  if (scalars.length) out.push({ type: "scalars", rows: scalars });
  if (stats.length) out.push({ type: "stats", rows: stats });
  return [...out, ...rest];
}
