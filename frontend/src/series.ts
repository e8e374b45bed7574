// Metric series as the API serves them (bucketed mean/min/max, see backend/downsample.py) and
// the transforms the charts apply: live points appended and re-bucketed, EMA smoothing, the
// x axis chosen among iteration, wall-clock and samples, metric groups, config differences.

export interface Series {
  name: string;
  count: number;
  downsampled: boolean;
  step: number[];
  wall_time: number[];
  value: number[];
  min: number[];
  max: number[];
  n: number[];
}

export interface Point {
  name: string;
  step: number;
  wall_time: number;
  value: number;
}

export function emptySeries(name: string): Series {
  return { name, count: 0, downsampled: false, step: [], wall_time: [], value: [], min: [], max: [], n: [] };
}

/** Merge neighbouring buckets pairwise (weighted by their row counts): half the points, the
 * same level and the same extremes, as the server's own buckets would have them. */
export function halve(s: Series): Series {
  const out = emptySeries(s.name);
  out.count = s.count;
  out.downsampled = true;
  for (let i = 0; i < s.step.length; i += 2) {
    if (i + 1 === s.step.length) {
      out.step.push(s.step[i]);
      out.wall_time.push(s.wall_time[i]);
      out.value.push(s.value[i]);
      out.min.push(s.min[i]);
      out.max.push(s.max[i]);
      out.n.push(s.n[i]);
      break;
    }
    const a = s.n[i], b = s.n[i + 1], n = a + b;
    out.step.push((s.step[i] * a + s.step[i + 1] * b) / n);
    out.wall_time.push((s.wall_time[i] * a + s.wall_time[i + 1] * b) / n);
    out.value.push((s.value[i] * a + s.value[i + 1] * b) / n);
    out.min.push(Math.min(s.min[i], s.min[i + 1]));
    out.max.push(Math.max(s.max[i], s.max[i + 1]));
    out.n.push(n);
  }
  return out;
}

/** The series with a live point added (in place). A point at a step already shown replaces
 * what is shown from that step on: a resumed run re-logs the steps after its checkpoint.
 * Past 2 * maxPoints the series is halved, so a long live run stays as light as a fresh load. */
export function appendPoint(s: Series, p: Point, maxPoints: number): Series {
  let cut = s.step.length;
  while (cut > 0 && s.step[cut - 1] >= p.step) cut--;
  if (cut < s.step.length) {
    for (const k of ["step", "wall_time", "value", "min", "max", "n"] as const) s[k].length = cut;
  }
  s.step.push(p.step);
  s.wall_time.push(p.wall_time);
  s.value.push(p.value);
  s.min.push(p.value);
  s.max.push(p.value);
  s.n.push(1);
  s.count += 1;
  return s.step.length > 2 * maxPoints ? halve(s) : s;
}

/** Debiased exponential moving average: s_k = w s_{k-1} + (1 - w) v_k, divided by 1 - w^k so
 * the first points are not pulled toward 0. Non-finite values are skipped (null kept). */
export function ema(values: readonly (number | null)[], weight: number): (number | null)[] {
  if (weight <= 0) return values.slice();
  let acc = 0, k = 0;
  return values.map((v) => {
    if (v === null || !Number.isFinite(v)) return null;
    acc = weight * acc + (1 - weight) * v;
    k += 1;
    return acc / (1 - Math.pow(weight, k));
  });
}

/** y(x) on the piecewise-linear curve through (xs, ys), xs increasing; clamped at the ends. */
export function interpolate(xs: readonly number[], ys: readonly number[], x: number): number | null {
  const n = xs.length;
  if (n === 0) return null;
  if (x <= xs[0]) return ys[0];
  if (x >= xs[n - 1]) return ys[n - 1];
  let lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (xs[mid] <= x) lo = mid;
    else hi = mid;
  }
  const t = (x - xs[lo]) / (xs[hi] - xs[lo]);
  return ys[lo] + t * (ys[hi] - ys[lo]);
}

export type XAxis = "samples" | "wall_time" | "iteration";

/** The x of each point: its step (iteration), its wall time, or the run's `samples` counter
 * at that step (read off the `samples` series). Null where it cannot be known. */
export function xValues(s: Series, axis: XAxis, samples?: Series): (number | null)[] {
  if (axis === "iteration") return s.step;
  if (axis === "wall_time") return s.wall_time;
  if (!samples || samples.step.length === 0) return s.step.map(() => null);
  return s.step.map((st) => interpolate(samples.step, samples.value, st));
}

export interface Group {
  key: string;
  title: string;
  stacked?: boolean;
}

export const GROUPS: Group[] = [
  { key: "imitation", title: "Imitation quality" },
  { key: "returns", title: "Returns" },
  { key: "reward", title: "Reward terms (stacked)", stacked: true },
  { key: "optim", title: "Optimisation" },
  { key: "disc", title: "Discriminator (AMP / GAIL)" },
  { key: "offline", title: "Offline: dataset, dynamics, MILO, BC" },
  { key: "throughput", title: "Throughput" },
  { key: "other", title: "Other" },
];

const OPTIM = new Set([
  "kl", "clip_fraction", "policy_loss", "value_loss", "entropy", "bound_loss",
  "value_target_mean", "surrogate_gain", "step_fraction", "step_accepted",
  "exploration_rate", "stochastic_fraction", "loss", "grad_norm",
]);
const THROUGHPUT = new Set(["samples", "iteration_samples", "samples_per_s", "rollout_samples_per_s", "iteration_s", "episodes"]);
const RETURNS = new Set(["episode_return", "reward_mean", "learned_episode_return", "style_reward_mean"]);

/** The chart group a metric name belongs to (the README lists the names training logs). */
export function groupOf(name: string): string {
  if (name.startsWith("reward/")) return "reward";
  if (name.startsWith("time/")) return "throughput"; // where an iteration's time went
  if (name.startsWith("episode_") && name !== "episode_return") return "imitation";
  if (RETURNS.has(name)) return "returns";
  if (name.startsWith("disc_")) return "disc";
  if (/^(bc_|dataset|dynamics|milo|model_|replay_|ipm_|train_loss|val_loss|bonus_|cost_mean|f_mean|eval_)/.test(name)) return "offline";
  if (OPTIM.has(name)) return "optim";
  if (THROUGHPUT.has(name)) return "throughput";
  return "other";
}

/** The order charts come in inside a group: the ones a researcher looks for first. */
const FIRST = ["episode_length", "episode_pose_error", "episode_dtw_cost", "episode_return", "kl",
  "clip_fraction", "policy_loss", "value_loss", "samples_per_s"];

export function chartOrder(a: string, b: string): number {
  const ia = FIRST.indexOf(a), ib = FIRST.indexOf(b);
  if (ia !== ib) return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib);
  return a < b ? -1 : a > b ? 1 : 0;
}

/** Running sums of the stacked series (bottom first), point by point on a shared x; a gap in
 * one layer leaves the layers above it resting on the ones below. */
export function stack(values: readonly (number | null)[][]): (number | null)[][] {
  const total: number[] = [];
  return values.map((row) =>
    row.map((v, i) => {
      if (v === null) return null;
      total[i] = (total[i] ?? 0) + v;
      return total[i];
    }),
  );
}

/** Nested config flattened to dotted keys, lists kept whole ("algo.gamma": 0.95). */
export function flatten(obj: unknown, prefix = "", out: Record<string, unknown> = {}): Record<string, unknown> {
  if (obj !== null && typeof obj === "object" && !Array.isArray(obj)) {
    const entries = Object.entries(obj as Record<string, unknown>);
    if (entries.length === 0 && prefix) out[prefix] = {};
    for (const [k, v] of entries) flatten(v, prefix ? `${prefix}.${k}` : k, out);
  } else if (prefix) {
    out[prefix] = obj;
  }
  return out;
}

/** The keys on which the configs differ, sorted, with each config's value (undefined: unset). */
export function configDiff(configs: readonly unknown[]): { key: string; values: unknown[] }[] {
  const flat = configs.map((c) => flatten(c));
  const keys = new Set(flat.flatMap((f) => Object.keys(f)));
  const rows: { key: string; values: unknown[] }[] = [];
  for (const key of [...keys].sort()) {
    const values = flat.map((f) => f[key]);
    const shown = values.map((v) => JSON.stringify(v));
    if (shown.some((s) => s !== shown[0])) rows.push({ key, values });
  }
  return rows;
}
