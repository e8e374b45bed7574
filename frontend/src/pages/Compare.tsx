// Compare runs: pick jobs (or an experiment), overlay a metric with a colour per run (or draw
// them as one group: mean or IQM with the service's bootstrap 95 % band), and tabulate where
// their configs differ and their final evaluations.
import { useEffect, useState } from "preact/hooks";
import type { EvalRecord, Experiment, GroupCurve, Job, JobTable } from "../api";
import { ApiError, get, metrics, seriesNames } from "../api";
import type { Line } from "../components/Chart";
import { Chart } from "../components/Chart";
import type { GroupX } from "../groups";
import { refusal } from "../groups";
import type { Series, XAxis } from "../series";
import { chartOrder, configDiff, ema, xValues } from "../series";
import { PALETTE, go, num } from "../util";
import { StateBadge } from "./Jobs";

interface Run {
  job: Job;
  names: { name: string }[];
  evals: EvalRecord[];
}

const EVAL_KEYS = ["return", "length", "success", "mpjpe_mm", "pose_error", "dtw_cost", "terminated"];

function finalEval(r: Run): Record<string, number> {
  const fromResult = r.job.result?.eval as Record<string, { mean: number }> | undefined;
  if (fromResult && Object.keys(fromResult).length) {
    return Object.fromEntries(Object.entries(fromResult).filter(([, v]) => v && typeof v === "object").map(([k, v]) => [k, v.mean]));
  }
  return r.evals.length ? r.evals[r.evals.length - 1].summary : {};
}

function show(v: unknown): string {
  if (v === undefined) return "—";
  return typeof v === "string" ? v : JSON.stringify(v);
}

const GROUP_X: Record<XAxis, GroupX> = { iteration: "step", samples: "samples", wall_time: "wall_time" };

/** The compared jobs as one curve from /api/groups/curve; a refusal (a run without the x
 * axis's metric, say) is shown as the service words it. */
function GroupChart({ ids, metric, axis, log }: { ids: number[]; metric: string; axis: XAxis; log: boolean }) {
  const [stat, setStat] = useState<"mean" | "iqm">("mean");
  const [curve, setCurve] = useState<GroupCurve | null>(null);
  const [error, setError] = useState<string | null>(null);
  useEffect(() => {
    const ctl = new AbortController();
    setCurve(null);
    setError(null);
    const q = new URLSearchParams({ job_ids: ids.join(","), metric, x: GROUP_X[axis], stat, points: "200" });
    get<GroupCurve>(`/api/groups/curve?${q}`, ctl.signal).then(setCurve, (e) => {
      if (!ctl.signal.aborted) setError(e instanceof ApiError ? refusal(e.detail) : String(e.message ?? e));
    });
    return () => ctl.abort();
  }, [ids.join(","), metric, axis, stat]);
  const lines = curve && curve.x.length ? [{ label: `${curve.label} (${stat === "iqm" ? "IQM" : "mean"})`, color: PALETTE[0], x: curve.x, y: curve.center, lo: curve.low, hi: curve.high }] : [];
  return (
    <div class="group-chart">
      <div class="toolbar">
        <label>centre <select id="compare-stat" value={stat} onChange={(e) => setStat((e.target as HTMLSelectElement).value as "mean" | "iqm")}><option value="mean">mean</option><option value="iqm">IQM</option></select></label>
        <span class="muted">shaded: bootstrap 95 % confidence band across {curve ? `the ${curve.runs} runs` : "the runs"}</span>
      </div>
      {error ? <p class="error" role="alert" id="group-error">{error}</p>
        : curve === null ? <p class="muted">Loading…</p>
        : <Chart title={`${metric} as one group`} lines={lines} log={log && curve.low.every((v) => v > 0)} xKind={axis} height={320} />}
    </div>
  );
}

export function ComparePage({ query }: { query: URLSearchParams }) {
  const ids = (query.get("ids") ?? "").split(",").map(Number).filter((n) => n > 0);
  const [runs, setRuns] = useState<Run[]>([]);
  const [metric, setMetric] = useState(query.get("metric") ?? "");
  const [axis, setAxis] = useState<XAxis>("iteration");
  const [smooth, setSmooth] = useState(0);
  const [log, setLog] = useState(false);
  const [grouped, setGrouped] = useState(false);
  const [curves, setCurves] = useState<Record<number, { s?: Series; samples?: Series }>>({});
  const [search, setSearch] = useState("");
  const [found, setFound] = useState<JobTable | null>(null);
  const [experiments, setExperiments] = useState<Experiment[]>([]);

  const setIds = (next: number[]) => {
    const q = new URLSearchParams(query);
    q.set("ids", [...new Set(next)].join(","));
    go(`/compare?${q}`);
  };

  useEffect(() => {
    get<Experiment[]>("/api/experiments").then(setExperiments);
  }, []);
  useEffect(() => {
    const t = setTimeout(() => {
      const p = new URLSearchParams({ limit: "20" });
      if (search) p.set("q", search);
      get<JobTable>(`/api/dashboard/jobs?${p}`).then(setFound);
    }, 200);
    return () => clearTimeout(t);
  }, [search]);
  useEffect(() => {
    Promise.all(
      ids.map(async (id) => ({
        job: await get<Job>(`/api/jobs/${id}`),
        names: (await seriesNames(id)).map((name) => ({ name })),
        evals: await get<EvalRecord[]>(`/api/jobs/${id}/evals`),
      })),
    ).then(setRuns);
  }, [ids.join(",")]);

  const allNames = [...new Set(runs.flatMap((r) => r.names.map((n) => n.name)))].sort(chartOrder);
  const shared = allNames.filter((n) => runs.every((r) => r.names.some((x) => x.name === n)));
  const chosen = metric && allNames.includes(metric) ? metric : shared[0] ?? allNames[0] ?? "";
  useEffect(() => {
    if (!chosen) return;
    Promise.all(
      runs.map(async (r) => {
        const want = r.names.some((n) => n.name === chosen) ? [chosen] : [];
        if (r.names.some((n) => n.name === "samples") && chosen !== "samples") want.push("samples");
        const got = want.length ? await metrics(r.job.id, want, 1000) : [];
        return [r.job.id, { s: got.find((x) => x.name === chosen), samples: got.find((x) => x.name === "samples") ?? (chosen === "samples" ? got[0] : undefined) }] as const;
      }),
    ).then((entries) => setCurves(Object.fromEntries(entries)));
  }, [chosen, runs]);

  const lines: Line[] = runs.flatMap((r, i) => {
    const c = curves[r.job.id];
    if (!c?.s) return [];
    return [{ label: `#${r.job.id}${r.job.name ? ` ${r.job.name}` : ""}`, color: PALETTE[i % PALETTE.length], x: xValues(c.s, axis, c.samples), y: ema(c.s.value, smooth) }];
  });
  const diff = configDiff(runs.map((r) => ({ kind: r.job.kind, ...r.job.config })));
  const finals = runs.map(finalEval);
  const evalKeys = EVAL_KEYS.filter((k) => finals.some((f) => Number.isFinite(f[k])));

  return (
    <section class="compare">
      <div class="toolbar">
        <h2>Compare runs</h2>
        <span class="spacer" />
        <select aria-label="experiment" onChange={async (e) => {
          const id = (e.target as HTMLSelectElement).value;
          if (!id) return;
          const t = await get<JobTable>(`/api/dashboard/jobs?experiment_id=${id}&limit=20`);
          setIds(t.items.map((j) => j.id));
        }}>
          <option value="">add an experiment's runs…</option>
          {experiments.map((x) => <option value={x.id}>{x.name}</option>)}
        </select>
      </div>
      <div class="card picker">
        <div class="runs">
          {runs.map((r, i) => (
            <span class="run-chip" style={{ borderColor: PALETTE[i % PALETTE.length] }}>
              <i style={{ background: PALETTE[i % PALETTE.length] }} />
              <a href={`#/jobs/${r.job.id}`}>#{r.job.id}</a> {r.job.kind} {r.job.name ?? ""} <StateBadge state={r.job.state} />
              <button type="button" class="x" aria-label={`remove ${r.job.id}`} onClick={() => setIds(ids.filter((x) => x !== r.job.id))}>×</button>
            </span>
          ))}
          {!runs.length && <span class="muted">Pick two or more runs below.</span>}
        </div>
        <input type="search" class="search" placeholder="Find runs to add (id, name, kind, motion…)" value={search} onInput={(e) => setSearch((e.target as HTMLInputElement).value)} />
        <div class="found">
          {found?.items.filter((j) => !ids.includes(j.id)).slice(0, 12).map((j) => (
            <button type="button" class="chip add-run" data-job={j.id} onClick={() => setIds([...ids, j.id])}>+ #{j.id} {j.kind} {j.name ?? j.motion ?? ""}</button>
          ))}
        </div>
      </div>
      {runs.length > 0 && (
        <>
          <div class="toolbar">
            <label>metric{" "}
              <select aria-label="metric" value={chosen} onChange={(e) => setMetric((e.target as HTMLSelectElement).value)}>
                {allNames.map((n) => <option value={n}>{n}</option>)}
              </select>
            </label>
            <label>x axis{" "}
              <select aria-label="x axis" value={axis} onChange={(e) => setAxis((e.target as HTMLSelectElement).value as XAxis)}>
                <option value="iteration">iteration</option><option value="samples">samples</option><option value="wall_time">wall clock</option>
              </select>
            </label>
            <label><input type="checkbox" id="as-group" checked={grouped} onChange={() => setGrouped(!grouped)} /> as one group</label>
            {!grouped && <label>smoothing <input type="range" min={0} max={0.99} step={0.01} value={smooth} onInput={(e) => setSmooth(Number((e.target as HTMLInputElement).value))} /></label>}
            <label><input type="checkbox" checked={log} onChange={() => setLog(!log)} /> log scale</label>
          </div>
          <div class="charts one">
            {chosen && (grouped ? <GroupChart ids={runs.map((r) => r.job.id)} metric={chosen} axis={axis} log={log} /> : <Chart title={chosen} lines={lines} log={log} xKind={axis} height={320} />)}
          </div>
          <div class="two-col">
            <div class="card">
              <h3>Config differences</h3>
              {diff.length === 0 ? <p class="muted">The configs are the same.</p> : (
                <table class="table diff">
                  <thead><tr><th>key</th>{runs.map((r, i) => <th style={{ color: PALETTE[i % PALETTE.length] }}>#{r.job.id}</th>)}</tr></thead>
                  <tbody>{diff.map((d) => <tr><td class="mono">{d.key}</td>{d.values.map((v) => <td class="mono">{show(v)}</td>)}</tr>)}</tbody>
                </table>
              )}
            </div>
            <div class="card">
              <h3>Final evaluations (mean) and last {chosen}</h3>
              <table class="table finals">
                <thead><tr><th>run</th>{evalKeys.map((k) => <th>{k}</th>)}<th>last {chosen}</th></tr></thead>
                <tbody>
                  {runs.map((r, i) => {
                    const s = curves[r.job.id]?.s;
                    return (
                      <tr>
                        <td style={{ color: PALETTE[i % PALETTE.length] }}>#{r.job.id}</td>
                        {evalKeys.map((k) => <td>{num(finals[i][k])}</td>)}
                        <td>{s && s.value.length ? num(s.value[s.value.length - 1], 4) : "–"}</td>
                      </tr>
                    );
                  })}
                </tbody>
              </table>
              {evalKeys.length === 0 && <p class="muted">None of these runs has an evaluation record.</p>}
            </div>
          </div>
        </>
      )}
    </section>
  );
}
