// The sweeps: each with its progress (trials by state) and its best trial so far.
import { useEffect, useState } from "preact/hooks";
import type { SweepSummary } from "../api";
import { get } from "../api";
import { fmt } from "../groups";
import { ago, go } from "../util";

export const TRIAL_STATES = ["running", "complete", "pruned", "failed"];

export function SweepsPage() {
  const [sweeps, setSweeps] = useState<SweepSummary[] | null>(null);
  useEffect(() => {
    let live = true;
    const load = () => get<SweepSummary[]>("/api/sweeps").then((s) => live && setSweeps(s));
    load();
    const t = setInterval(load, 3000);
    return () => {
      live = false;
      clearInterval(t);
    };
  }, []);
  if (!sweeps) return <p class="muted">Loading…</p>;
  return (
    <section>
      <div class="toolbar"><h2>Sweeps</h2><span class="muted">submit one with <code>mimiclab sweep submit FILE.yaml</code> (docs/sweeps.md)</span></div>
      {sweeps.length === 0 && <p class="muted empty">No sweep yet.</p>}
      {sweeps.length > 0 && (
        <table class="table jobs sweeps">
          <thead>
            <tr><th>#</th><th>Name</th><th>Kind</th><th>State</th><th>Trials</th><th>Objective</th><th>Best</th><th>Created</th></tr>
          </thead>
          <tbody>
            {sweeps.map((s) => {
              const made = Object.values(s.trials).reduce((a, b) => a + b, 0);
              return (
                <tr class="sweep-row" onClick={() => go(`/sweeps/${s.id}`)}>
                  <td class="mono">{s.id}</td>
                  <td>{s.name ?? <span class="muted">–</span>}</td>
                  <td>{s.kind}</td>
                  <td><span class={`badge ${s.state === "finished" ? "s-succeeded" : s.state === "running" ? "s-running" : "s-cancelled"}`}>{s.state}</span></td>
                  <td>
                    {made} / {s.trials_total}{" "}
                    <span class="muted">{TRIAL_STATES.filter((k) => s.trials[k]).map((k) => `${s.trials[k]} ${k}`).join(", ")}</span>
                  </td>
                  <td class="mono">{s.objective.mode} {s.objective.metric} ({s.objective.direction})</td>
                  <td>{s.best ? <>#{s.best.number}: <b>{fmt(s.best.value)}</b></> : <span class="muted">–</span>}</td>
                  <td>{ago(s.created_at)}</td>
                </tr>
              );
            })}
          </tbody>
        </table>
      )}
    </section>
  );
}
