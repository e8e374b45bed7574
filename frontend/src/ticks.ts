// Axis tick labels for the charts.

/** A tick label with as many decimals as the tick spacing needs (entropy -44.1512 vs -44.1513
 * must not both read -44.15), large values in k/M/G. */
export function tickLabel(v: number | null, incr: number): string {
  if (v === null || !Number.isFinite(v)) return "";
  const a = Math.abs(v);
  const unit = a >= 1e9 ? [1e9, "G"] : a >= 1e6 ? [1e6, "M"] : a >= 1e4 ? [1e3, "k"] : [1, ""];
  const scale = unit[0] as number;
  const step = Math.abs(incr) / scale || 1;
  const decimals = Math.min(8, Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));
  if (scale === 1 && a !== 0 && (a < 1e-4 || decimals > 6)) return v.toExponential(2);
  return `${(v / scale).toFixed(decimals)}${unit[1]}`;
}

/** A log axis' ticks are powers and their multiples: three significant digits. */
export function logTickLabel(v: number | null): string {
  if (v === null || !Number.isFinite(v)) return "";
  const a = Math.abs(v);
  if (a >= 1e4) return tickLabel(v, a / 10);
  return a !== 0 && a < 1e-3 ? v.toExponential(0) : String(+v.toPrecision(3));
}
