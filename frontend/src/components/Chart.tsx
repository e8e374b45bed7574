// A uPlot chart of one or more lines on their own x values (joined onto one x), with optional
// min/max bands, markers-only lines (evaluation points), stacking fills and a log y axis.
import { useEffect, useRef } from "preact/hooks";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import { logTickLabel, tickLabel } from "../ticks";

export interface Line {
  label: string;
  color: string;
  x: readonly (number | null)[];
  y: readonly (number | null)[];
  lo?: readonly (number | null)[];
  hi?: readonly (number | null)[];
  /** markers only (evaluation points) */
  markers?: boolean;
  /** fill down to the line before it (stacked areas) */
  fill?: boolean;
}

interface Props {
  title: string;
  lines: Line[];
  log?: boolean;
  xKind?: "samples" | "wall_time" | "iteration";
  height?: number;
}

function clockLabel(s: number): string {
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = Math.floor(s % 60);
  return h ? `${h}:${String(m).padStart(2, "0")}:${String(sec).padStart(2, "0")}` : `${m}:${String(sec).padStart(2, "0")}`;
}

/** Columns [x, y, lo?, hi?] per line, x ascending and non-null, positive where log. */
function table(line: Line, log: boolean): number[][] {
  const cols: (number | null)[][] = [[], [], [], []];
  const ok = (v: number | null | undefined) => (v === null || v === undefined || !Number.isFinite(v) || (log && v <= 0) ? null : v);
  for (let i = 0; i < line.x.length; i++) {
    const x = line.x[i];
    if (x === null || !Number.isFinite(x)) continue;
    cols[0].push(x);
    cols[1].push(ok(line.y[i]));
    if (line.lo && line.hi) {
      cols[2].push(ok(line.lo[i]));
      cols[3].push(ok(line.hi[i]));
    }
  }
  return (line.lo && line.hi ? cols : cols.slice(0, 2)) as number[][];
}

export function Chart({ title, lines, log = false, xKind = "iteration", height = 200 }: Props) {
  const box = useRef<HTMLDivElement>(null);
  const plot = useRef<uPlot | null>(null);
  const shape = lines.map((l) => `${l.label}|${l.color}|${!!l.lo}|${!!l.markers}|${!!l.fill}`).join(",");
  const structure = `${shape}|${log}|${xKind}|${height}`;

  const data = (): uPlot.AlignedData => {
    const tables = lines.map((l) => table(l, log));
    if (tables.length === 1) return tables[0] as unknown as uPlot.AlignedData;
    return uPlot.join(tables as unknown as uPlot.AlignedData[]);
  };

  useEffect(() => {
    const el = box.current!;
    if (!lines.length) return;
    const series: uPlot.Series[] = [{ label: xKind === "wall_time" ? "wall clock" : xKind }];
    const bands: uPlot.Band[] = [];
    let prevMain = -1;
    for (const l of lines) {
      const idx = series.length;
      if (l.markers) {
        series.push({ label: l.label, stroke: l.color, width: 0, paths: () => null, points: { show: true, size: 9, fill: l.color, stroke: "#fff", width: 1.5 } });
      } else {
        series.push({ label: l.label, stroke: l.color, width: 1.6, spanGaps: true, points: { show: false } });
        if (l.fill) {
          if (prevMain > 0) bands.push({ series: [idx, prevMain], fill: `${l.color}55` });
          else series[idx].fill = `${l.color}55`;
        }
      }
      if (l.lo && l.hi) {
        series.push({ label: `${l.label} min`, stroke: "transparent", spanGaps: true, points: { show: false }, show: true });
        series.push({ label: `${l.label} max`, stroke: "transparent", spanGaps: true, points: { show: false }, show: true });
        bands.push({ series: [idx + 2, idx + 1], fill: `${l.color}26` });
      }
      if (!l.markers) prevMain = idx;
    }
    const opts: uPlot.Options = {
      width: el.clientWidth || 400,
      height,
      series,
      bands,
      legend: { show: true, live: true },
      cursor: { drag: { x: true, y: false } },
      // stacked areas rest on zero
      scales: { x: { time: false }, y: log ? { distr: 3 } : lines.some((l) => l.fill) ? { range: (_u, lo, hi) => [Math.min(0, lo), hi + (hi - Math.min(0, lo)) * 0.05] } : {} },
      axes: [
        { values: (_u, ticks, _i, _space, incr) => ticks.map((t) => (xKind === "wall_time" ? clockLabel(t) : tickLabel(t, incr))), size: 36 },
        {
          values: (_u, ticks, _i, _space, incr) => ticks.map((t) => (log ? logTickLabel(t) : tickLabel(t, incr))),
          size: (_u, values) => 22 + 7.5 * Math.max(3, ...(values ?? []).map((v) => String(v).length)),
        },
      ],
    };
    const u = new uPlot(opts, data(), el);
    plot.current = u;
    const ro = new ResizeObserver(() => u.setSize({ width: el.clientWidth, height }));
    ro.observe(el);
    return () => {
      ro.disconnect();
      u.destroy();
      plot.current = null;
    };
  }, [structure]);

  useEffect(() => {
    if (lines.length) plot.current?.setData(data());
  });

  if (!lines.length) {
    return (
      <figure class="chart" data-metric={title} data-points={0}>
        <figcaption>{title}</figcaption>
        <div ref={box} class="chart-empty muted">no data</div>
      </figure>
    );
  }
  const points = lines.reduce((n, l) => n + (l.markers || l.label === "raw" ? 0 : l.y.length), 0);
  return (
    <figure class="chart" data-metric={title} data-points={points}>
      <figcaption>{title}</figcaption>
      <div ref={box} />
    </figure>
  );
}
