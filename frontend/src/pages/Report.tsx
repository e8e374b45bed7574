// A job's evaluation records drawn as a report: for the offline stages (dataset statistics and
// histograms, dynamics replay error, MILO and BC evaluations) and any other kind that writes them.
import { useEffect, useState } from "preact/hooks";
import type { EvalRecord, Job } from "../api";
import { get } from "../api";
import { Chart } from "../components/Chart";
import type { Block } from "../report";
import type { Viewer3D as ViewerType } from "../components/Viewer3D";
import { describeRecord, trajectoryOf } from "../report";
import { num } from "../util";

const OFFLINE = new Set(["dataset", "dynamics", "milo", "bc"]);
export const isOffline = (kind: string) => OFFLINE.has(kind);

function Histogram({ title, counts, edges }: { title: string; counts: number[]; edges: number[] }) {
  const w = 420, h = 170, pad = 28;
  const top = Math.max(1, ...counts);
  const bw = (w - pad) / counts.length;
  return (
    <figure class="chart histogram" data-metric={title}>
      <figcaption>{title}</figcaption>
      <svg viewBox={`0 0 ${w} ${h + 22}`} width="100%" role="img" aria-label={`${title} histogram`}>
        {counts.map((c, i) => {
          const bh = (c / top) * (h - 10);
          return (
            <rect x={pad + i * bw + 1} y={h - bh} width={Math.max(1, bw - 2)} height={bh} fill="#2563eb" opacity="0.75">
              <title>{`${num(edges[i])} – ${num(edges[i + 1])}: ${c}`}</title>
            </rect>
          );
        })}
        <line x1={pad} x2={w} y1={h} y2={h} stroke="#94a3b8" />
        <text x={pad} y={h + 16} font-size="11" fill="#64748b">{num(edges[0])}</text>
        <text x={w} y={h + 16} font-size="11" fill="#64748b" text-anchor="end">{num(edges[edges.length - 1])}</text>
        <text x={pad - 4} y={12} font-size="11" fill="#64748b" text-anchor="end">{top}</text>
      </svg>
    </figure>
  );
}

function BlockView({ b }: { b: Block }) {
  if (b.type === "scalars") {
    return (
      <table class="table kv">
        <tbody>{b.rows.map(([k, v]) => <tr><td class="mono">{k}</td><td>{typeof v === "number" ? num(v, 4) : String(v)}</td></tr>)}</tbody>
      </table>
    );
  }
  if (b.type === "stats") {
    return (
      <table class="table stats">
        <thead><tr><th /><th>mean</th><th>std</th><th>min</th><th>max</th></tr></thead>
        <tbody>{b.rows.map((r) => <tr><td class="mono">{r.key}</td><td>{num(r.mean, 4)}</td><td>{num(r.std, 3)}</td><td>{num(r.min, 4)}</td><td>{num(r.max, 4)}</td></tr>)}</tbody>
      </table>
    );
  }
  if (b.type === "histogram") return <Histogram title={b.key} counts={b.counts} edges={b.edges} />;
  if (b.type === "curve") {
    return <Chart title={b.key} lines={[{ label: b.key, color: "#2563eb", x: b.values.map((_, i) => i), y: b.values }]} height={180} />;
  }
  const rows = b.rows.slice(0, 200);
  return (
    <div class="table-wrap">
      <h4>{b.key} <span class="muted">({b.rows.length} rows{b.rows.length > 200 ? ", first 200 shown" : ""})</span></h4>
      <table class="table">
        <thead><tr>{b.columns.map((c) => <th>{c}</th>)}</tr></thead>
        <tbody>{rows.map((r) => <tr>{b.columns.map((c) => <td>{typeof r[c] === "number" ? num(r[c] as number, 4) : r[c] === undefined ? "" : String(r[c])}</td>)}</tr>)}</tbody>
      </table>
    </div>
  );
}

function TrajectoryView({ record }: { record: Record<string, unknown> }) {
  const [Viewer, setViewer] = useState<typeof ViewerType | null>(null);
  const t = trajectoryOf(record);
  useEffect(() => {
    if (t) import("../components/Viewer3D").then((mod) => setViewer(() => mod.Viewer3D));
  }, [!!t]);
  if (!t) return null;
  return (
    <div class="trajectory">
      <h4>Evaluation episode in 3D {t.reference && <span class="muted">(beside its reference)</span>}</h4>
      {Viewer ? <Viewer frames={t.frames} parents={t.parents} fps={t.fps} ghost={t.reference} /> : <p class="muted">loading the viewer…</p>}
    </div>
  );
}

export function Report({ job, evals }: { job: Job; evals: EvalRecord[] }) {
  const [records, setRecords] = useState<Record<string, Record<string, unknown>>>({});
  const names = evals.map((e) => e.name).join(",");
  useEffect(() => {
    for (const e of evals) {
      get<Record<string, unknown>>(`/api/jobs/${job.id}/evals/${encodeURIComponent(e.name)}`).then((r) => setRecords((all) => ({ ...all, [e.name]: r })));
    }
  }, [job.id, names]);
  const result = job.result ? describeRecord(job.result) : [];
  const timeline = evals.filter((e) => Object.keys(e.summary).length);
  const quantities = [...new Set(timeline.flatMap((e) => Object.keys(e.summary)))];
  return (
    <div class="report">
      {isOffline(job.kind) && <p class="muted">Offline stage <b>{job.kind}</b>: its learning curves are under Curves; its records below.</p>}
      {result.length > 0 && (
        <div class="card report-block"><h3>Result</h3>{result.map((b) => <BlockView b={b} />)}</div>
      )}
      {timeline.length > 1 && (
        <div class="card report-block">
          <h3>Evaluations over training (means)</h3>
          <div class="table-wrap">
            <table class="table eval-timeline">
              <thead><tr><th>record</th><th>iteration</th><th>samples</th>{quantities.map((q) => <th>{q}</th>)}</tr></thead>
              <tbody>
                {timeline.map((e) => (
                  <tr><td class="mono">{e.name}</td><td>{e.iteration ?? ""}</td><td>{num(e.samples)}</td>{quantities.map((q) => <td>{num(e.summary[q], 4)}</td>)}</tr>
                ))}
              </tbody>
            </table>
          </div>
        </div>
      )}
      {evals.length === 0 && <p class="muted empty">No evaluation records (they are read where the API shares the workers' disk).</p>}
      {evals.map((e) => (
        <div class="card report-block" data-record={e.name}>
          <h3>{e.name}{e.iteration !== null ? ` · iteration ${e.iteration}` : ""}</h3>
          {records[e.name] ? describeRecord(records[e.name]).map((b) => <BlockView b={b} />) : <p class="muted">loading…</p>}
          {records[e.name] && <TrajectoryView record={records[e.name]} />}
        </div>
      ))}
    </div>
  );
}
