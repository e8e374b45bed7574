// One sweep: its best trial (cloned as a job in one click), the parameter importances, the
// trials on parallel coordinates, the group curves (the seeds of each point as mean or IQM
// with a bootstrap 95 % band) and the trial table.
import { useEffect, useState } from "preact/hooks";
import type { GroupCurve, Job, SweepDetail, SweepTrial } from "../api";
import { get, post } from "../api";
import { Chart } from "../components/Chart";
import { axes, fmt, polyline } from "../groups";
import { PALETTE, go } from "../util";

const STATE_COLOR: Record<string, string> = { complete: "#16a34a", pruned: "#ea580c", failed: "#dc2626", running: "#2563eb" };

function Importances({ values }: { values: Record<string, number> }) {
  const entries = Object.entries(values).sort((a, b) => b[1] - a[1]);
  if (!entries.length) return <p class="muted">Importances appear once two finished trials differ in their parameters.</p>;
  return (
    <table class="importances">
      <tbody>
        {entries.map(([name, v]) => (
          <tr class="importance" data-param={name}>
            <td class="mono">{name}</td>
            <td style={{ width: "60%" }}><div class="bar" style={{ width: `${Math.max(1, v * 100)}%`, background: "#2563eb", height: "12px", borderRadius: "3px" }} /></td>
            <td class="mono">{(v * 100).toFixed(1)} %</td>
          </tr>
        ))}
      </tbody>
    </table>
  );
}

function ParallelCoordinates({ sweep }: { sweep: SweepDetail }) {
  const width = 720, height = 220, pad = 28;
  const ax = axes(sweep.spec.space, sweep.trial_list, sweep.objective.metric);
  const step = ax.length > 1 ? (width - 2 * pad) / (ax.length - 1) : 0;
  return (
    <svg class="parallel" width="100%" viewBox={`0 0 ${width} ${height}`} role="img" aria-label="trials on parallel coordinates">
      {/* a pruned or failed trial has no objective: its line stops at the last parameter */}
      {sweep.trial_list.map((t) => (
        <polyline class={`trial-line t-${t.state}`} data-trial={t.number} points={polyline(t, ax, width, height, pad)} fill="none" stroke={STATE_COLOR[t.state] ?? "#475569"} stroke-opacity={t.state === "complete" ? 0.75 : 0.35} stroke-width={sweep.best?.number === t.number ? 3 : 1.4} />
      ))}
      {ax.map((a, i) => (
        <g class="axis" transform={`translate(${pad + i * step},0)`}>
          <line y1={pad} y2={height - pad} stroke="#94a3b8" />
          <text y={pad - 10} text-anchor={i === 0 ? "start" : i === ax.length - 1 ? "end" : "middle"} font-size="12" font-weight="600">{a.name}</text>
          {a.ticks.map((t) => (
            <text x={i === ax.length - 1 ? -4 : 4} text-anchor={i === ax.length - 1 ? "end" : "start"} y={height - pad - t.at * (height - 2 * pad) + 4} font-size="10" fill="#64748b">{t.label}</text>
          ))}
        </g>
      ))}
    </svg>
  );
}

function Groups({ sweep }: { sweep: SweepDetail }) {
  const [stat, setStat] = useState<"mean" | "iqm">("mean");
  const [x, setX] = useState<"step" | "samples" | "wall_time">("step");
  const [groups, setGroups] = useState<GroupCurve[] | null>(null);
  const [log, setLog] = useState(true);
  const done = Object.entries(sweep.trials).filter(([k]) => k !== "running").reduce((a, [, n]) => a + n, 0);
  useEffect(() => {
    get<GroupCurve[]>(`/api/sweeps/${sweep.id}/groups?stat=${stat}&x=${x}&points=200`).then(setGroups);
  }, [sweep.id, stat, x, done]);
  const lines = (groups ?? []).filter((g) => g.x.length).map((g, i) => ({
    label: `${g.label} (${g.runs} seeds)`,
    color: PALETTE[i % PALETTE.length],
    x: g.x,
    y: g.center,
    lo: g.low,
    hi: g.high,
  }));
  return (
    <div class="groups">
      <div class="toolbar">
        <h3>Groups: {sweep.objective.metric}</h3>
        <label>centre <select id="group-stat" value={stat} onChange={(e) => setStat((e.target as HTMLSelectElement).value as "mean" | "iqm")}><option value="mean">mean</option><option value="iqm">IQM</option></select></label>
        <label>against <select id="group-x" value={x} onChange={(e) => setX((e.target as HTMLSelectElement).value as "step" | "samples" | "wall_time")}><option value="step">steps</option><option value="samples">samples</option><option value="wall_time">wall clock</option></select></label>
        <label><input type="checkbox" id="group-log" checked={log} onChange={(e) => setLog((e.target as HTMLInputElement).checked)} /> log y</label>
        <span class="muted">shaded: bootstrap 95 % confidence band across the seeds</span>
      </div>
      {groups === null ? <p class="muted">Loading…</p> : <Chart title={`${sweep.objective.metric} by group`} lines={lines} log={log && lines.every((l) => l.lo.every((v) => v > 0))} xKind={x === "step" ? "iteration" : x === "samples" ? "samples" : "wall_time"} height={260} />}
    </div>
  );
}

function TrialTable({ sweep }: { sweep: SweepDetail }) {
  const names = Object.keys(sweep.spec.space);
  return (
    <table class="table jobs trials">
      <thead>
        <tr><th>#</th>{names.map((n) => <th class="mono">{n}</th>)}<th>Seed</th><th>State</th><th>{sweep.objective.metric}</th><th>Pruned at</th><th>Job</th></tr>
      </thead>
      <tbody>
        {sweep.trial_list.map((t: SweepTrial) => (
          <tr class={`trial-row t-${t.state}`} data-trial={t.number} onClick={() => t.job_id && go(`/jobs/${t.job_id}`)}>
            <td class="mono">{t.number}{sweep.best?.number === t.number && <span class="chip on best-mark" style={{ marginLeft: "6px" }}>best</span>}</td>
            {names.map((n) => <td class="mono">{fmt(t.params[n])}</td>)}
            <td class="mono">{t.seed}</td>
            <td><span class="badge" style={{ background: STATE_COLOR[t.state] ?? "#475569" }}>{t.state}</span>{t.error && <span class="muted" title={t.error}> ⚠</span>}</td>
            <td class="mono objective">{t.value === null ? "–" : fmt(t.value)}</td>
            <td class="mono pruned-at">{t.pruned_step ?? "–"}</td>
            <td>{t.job_id ? <a href={`#/jobs/${t.job_id}`} class="chip">#{t.job_id} {t.job_state}</a> : "–"}</td>
          </tr>
        ))}
      </tbody>
    </table>
  );
}

export function SweepPage({ id }: { id: number }) {
  const [sweep, setSweep] = useState<SweepDetail | null>(null);
  const [error, setError] = useState<string | null>(null);
  const load = () => get<SweepDetail>(`/api/sweeps/${id}`).then(setSweep, (e) => setError(String(e.message ?? e)));
  useEffect(() => {
    load();
    const t = setInterval(() => sweep?.state !== "running" || load(), 3000);
    return () => clearInterval(t);
  }, [id, sweep?.state]);
  if (error) return <p class="error">{error}</p>;
  if (!sweep) return <p class="muted">Loading…</p>;
  const cloneBest = async () => {
    const job = await post<Job>(`/api/jobs/${sweep.best!.job_id}/clone`, { name: `${sweep.name ?? `sweep ${sweep.id}`} best (trial ${sweep.best!.number})` });
    go(`/jobs/${job.id}`);
  };
  const made = Object.values(sweep.trials).reduce((a, b) => a + b, 0);
  return (
    <section class="sweep">
      <div class="toolbar">
        <h2>Sweep {sweep.id}{sweep.name ? `: ${sweep.name}` : ""}</h2>
        <span class={`badge ${sweep.state === "finished" ? "s-succeeded" : sweep.state === "running" ? "s-running" : "s-cancelled"}`} id="sweep-state">{sweep.state}</span>
        <span class="muted">{sweep.kind} · {sweep.spec.sampler.type} sampler · pruner {sweep.spec.pruner.type} · {made} / {sweep.trials_total} trials</span>
        <span class="spacer" />
        {sweep.best?.job_id && <button type="button" id="clone-best" onClick={cloneBest}>Clone best as job</button>}
        {sweep.state === "running" && <button type="button" id="cancel-sweep" onClick={() => post(`/api/sweeps/${id}/cancel`).then(load)}>Cancel sweep</button>}
      </div>
      <div class="card">
        <p id="best">
          {sweep.best ? <>Best: trial #{sweep.best.number}, {sweep.objective.mode} {sweep.objective.metric} = <b>{fmt(sweep.best.value)}</b> at {Object.entries(sweep.best.params).map(([k, v]) => `${k} = ${fmt(v)}`).join(", ")} (seed {sweep.best.seed})</>
            : <span class="muted">No trial has finished yet.</span>}
        </p>
        <h3>Parameter importances</h3>
        <Importances values={sweep.importances} />
      </div>
      <div class="card"><h3>Trials on parallel coordinates</h3><ParallelCoordinates sweep={sweep} /></div>
      <div class="card"><Groups sweep={sweep} /></div>
      <TrialTable sweep={sweep} />
    </section>
  );
}
