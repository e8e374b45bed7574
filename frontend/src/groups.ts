// Sweep views without the DOM: the parallel-coordinates geometry of a sweep's trials, trial
// labels, and a group's centre line (mean or IQM) for runs drawn in the browser. The
// service's bootstrap bands come from /api/sweeps/{id}/groups; these helpers only place them.

export interface SpaceDim {
  low?: number;
  high?: number;
  log?: boolean;
  integer?: boolean;
  choice?: unknown[];
}

export interface TrialPoint {
  number: number;
  params: Record<string, unknown>;
  state: string;
  value: number | null;
}

export interface Axis {
  name: string;
  /** position of a value on the axis in [0, 1] (0 at the bottom), null when off it */
  place: (v: unknown) => number | null;
  ticks: { at: number; label: string }[];
}

export function fmt(v: unknown): string {
  if (typeof v === "number") return Number.isInteger(v) ? String(v) : String(Number(v.toPrecision(3)));
  return typeof v === "string" ? v : JSON.stringify(v);
}

function numericAxis(name: string, lo: number, hi: number, log: boolean): Axis {
  const f = (x: number) => (log ? Math.log10(x) : x);
  const a = f(lo), b = f(hi);
  const place = (v: unknown) => {
    if (typeof v !== "number" || !Number.isFinite(v) || (log && v <= 0)) return null;
    return b === a ? 0.5 : (f(v) - a) / (b - a);
  };
  const ticks = [lo, hi].map((t) => ({ at: place(t) ?? 0.5, label: fmt(t) }));
  return { name, place, ticks };
}

/** One axis per space field (a choice's values evenly spaced), then the objective's. */
export function axes(space: Record<string, SpaceDim>, trials: TrialPoint[], objective: string): Axis[] {
  const out: Axis[] = [];
  for (const [name, dim] of Object.entries(space)) {
    if (dim.choice) {
      const keys = dim.choice.map((c) => JSON.stringify(c));
      const n = keys.length;
      out.push({
        name,
        place: (v) => {
          const i = keys.indexOf(JSON.stringify(v));
          return i < 0 ? null : n === 1 ? 0.5 : i / (n - 1);
        },
        ticks: dim.choice.map((c, i) => ({ at: n === 1 ? 0.5 : i / (n - 1), label: fmt(c) })),
      });
    } else {
      out.push(numericAxis(name, dim.low ?? 0, dim.high ?? 1, !!dim.log));
    }
  }
  const values = trials.map((t) => t.value).filter((v): v is number => v !== null && Number.isFinite(v));
  const lo = values.length ? Math.min(...values) : 0, hi = values.length ? Math.max(...values) : 1;
  out.push({ ...numericAxis(objective, lo, hi, false), name: objective });
  return out;
}

/** The polyline of a trial across the axes, in a width × height box (SVG y grows down);
 * axes it has no value on are skipped. */
export function polyline(trial: TrialPoint, ax: Axis[], width: number, height: number, pad = 24): string {
  const step = ax.length > 1 ? (width - 2 * pad) / (ax.length - 1) : 0;
  const pts: string[] = [];
  ax.forEach((a, i) => {
    const v = i === ax.length - 1 ? trial.value : trial.params[a.name];
    const p = a.place(v);
    if (p === null) return;
    pts.push(`${(pad + i * step).toFixed(1)},${(height - pad - p * (height - 2 * pad)).toFixed(1)}`);
  });
  return pts.join(" ");
}

export function iqm(values: number[]): number {
  // the mean of the middle half: floor(n / 4) values cut from each end, as the service's
  // scipy.stats.trim_mean(values, 0.25) does
  const s = [...values].sort((a, b) => a - b);
  const cut = Math.floor(s.length / 4);
  const mid = s.slice(cut, s.length - cut);
  return mid.reduce((a, b) => a + b, 0) / mid.length;
}

export function mean(values: number[]): number {
  return values.reduce((a, b) => a + b, 0) / values.length;
}

/** The value of a run (x ascending) at x, linearly interpolated; ends held. */
export function interp(xs: ArrayLike<number>, ys: ArrayLike<number>, x: number, from = 0): [number, number] {
  let i = from;
  while (i < xs.length - 1 && xs[i + 1] < x) i++;
  if (x <= xs[0]) return [ys[0], 0];
  if (i >= xs.length - 1) return [ys[xs.length - 1], xs.length - 1];
  const t = (x - xs[i]) / (xs[i + 1] - xs[i] || 1);
  return [ys[i] + t * (ys[i + 1] - ys[i]), i];
}

/** A group's centre line on `points` x values across the range every run covers: each run is
 * walked once (O(run length + points)), so 20 runs of 100 k points take milliseconds. */
export function centreLine(runs: { x: ArrayLike<number>; y: ArrayLike<number> }[], stat: "mean" | "iqm", points = 200): { x: number[]; y: number[] } {
  const live = runs.filter((r) => r.x.length > 0);
  if (!live.length) return { x: [], y: [] };
  const lo = Math.max(...live.map((r) => r.x[0]));
  const hi = Math.min(...live.map((r) => r.x[r.x.length - 1]));
  const n = hi > lo ? points : 1;
  const xs = Array.from({ length: n }, (_, k) => (n === 1 ? lo : lo + ((hi - lo) * k) / (n - 1)));
  const at = live.map(() => 0);
  const ys = xs.map((x) => {
    const vals = live.map((r, j) => {
      const [v, i] = interp(r.x, r.y, x, at[j]);
      at[j] = i;
      return v;
    });
    return stat === "iqm" ? iqm(vals) : mean(vals);
  });
  return { x: xs, y: ys };
}

export type GroupX = "step" | "samples" | "wall_time";

/** The words of an API refusal's detail ([{loc, msg}] or a string), for showing as is. */
export function refusal(detail: unknown): string {
  if (Array.isArray(detail)) return detail.map((d) => (d && typeof d === "object" && "msg" in d ? String(d.msg) : JSON.stringify(d))).join("; ");
  return typeof detail === "string" ? detail : JSON.stringify(detail);
}
