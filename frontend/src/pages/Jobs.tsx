// The jobs table: state chips, kind/experiment filters, search, paging, live refresh, and
// cancel / retry / clone on each row; tick rows to compare them.
import { useEffect, useRef, useState } from "preact/hooks";
import type { Experiment, JobRow, JobTable, Progress } from "../api";
import { ApiError, get, post } from "../api";
import { STATES, ago, duration, go, num } from "../util";

const PAGE = 100;
const REFRESH_MS = 2000;

export function ProgressBar({ p, state }: { p: Progress; state: string }) {
  const frac = p.total ? Math.max(0, Math.min(1, (p.done ?? 0) / p.total)) : state === "succeeded" ? 1 : 0;
  const text = p.total ? `${num(p.done ?? 0)} / ${num(p.total)} ${p.unit ?? ""}` : state === "queued" ? "waiting" : "";
  return (
    <div class="progress" title={text}>
      <div class={`bar s-${state}`} style={{ width: `${(frac * 100).toFixed(1)}%` }} />
      <span>{p.total ? `${Math.floor(frac * 100)}% · ${text}` : text}</span>
    </div>
  );
}

export function StateBadge({ state, cancelling }: { state: string; cancelling?: boolean }) {
  return <span class={`badge s-${state}`}>{cancelling && state === "running" ? "cancelling" : state}</span>;
}

export async function act(job: { id: number }, what: "cancel" | "retry"): Promise<string | null> {
  try {
    await post(`/api/jobs/${job.id}/${what}`);
    return null;
  } catch (e) {
    return e instanceof ApiError ? String(e.detail) : String(e);
  }
}

export function JobsPage({ query }: { query: URLSearchParams }) {
  const [table, setTable] = useState<JobTable | null>(null);
  const [experiments, setExperiments] = useState<Experiment[]>([]);
  const [search, setSearch] = useState(query.get("q") ?? "");
  const [selected, setSelected] = useState<Set<number>>(new Set());
  const [message, setMessage] = useState<string | null>(null);
  const state = query.get("state") ?? "";
  const kind = query.get("kind") ?? "";
  const exp = query.get("experiment") ?? "";
  const page = Number(query.get("page") ?? "0");
  const q = query.get("q") ?? "";
  const seq = useRef(0);

  const setQuery = (changes: Record<string, string>) => {
    const next = new URLSearchParams(query);
    for (const [k, v] of Object.entries(changes)) {
      if (v) next.set(k, v);
      else next.delete(k);
    }
    if (!("page" in changes)) next.delete("page");
    go(`/jobs?${next}`);
  };

  const load = async () => {
    const params = new URLSearchParams({ limit: String(PAGE), offset: String(page * PAGE) });
    if (state) params.set("state", state);
    if (kind) params.set("kind", kind);
    if (exp) params.set("experiment_id", exp);
    if (q) params.set("q", q);
    const mine = ++seq.current;
    const t = await get<JobTable>(`/api/dashboard/jobs?${params}`);
    if (mine === seq.current) setTable(t); // a slower, older answer never overwrites a newer one
  };

  useEffect(() => {
    load();
    const t = setInterval(() => document.visibilityState === "visible" && load(), REFRESH_MS);
    return () => clearInterval(t);
  }, [state, kind, exp, q, page]);
  useEffect(() => {
    get<Experiment[]>("/api/experiments").then(setExperiments);
  }, []);
  // search as you type, a moment after the last key
  useEffect(() => {
    if (search === q) return;
    const t = setTimeout(() => setQuery({ q: search }), 250);
    return () => clearTimeout(t);
  }, [search]);

  const doAct = async (row: JobRow, what: "cancel" | "retry") => {
    setMessage(await act(row, what));
    load();
  };
  const toggle = (id: number) => {
    const next = new Set(selected);
    if (next.has(id)) next.delete(id);
    else next.add(id);
    setSelected(next);
  };
  const all = table ? Object.values(table.counts).reduce((a, b) => a + b, 0) : 0;
  const pages = table ? Math.max(1, Math.ceil(table.total / PAGE)) : 1;

  return (
    <section>
      <div class="toolbar">
        <h2>Jobs</h2>
        <div class="chips" role="group" aria-label="state">
          <button type="button" class={`chip ${state ? "" : "on"}`} onClick={() => setQuery({ state: "" })}>all {all}</button>
          {STATES.map((s) => (
            <button type="button" class={`chip c-${s} ${state === s ? "on" : ""}`} onClick={() => setQuery({ state: state === s ? "" : s })}>
              {s} {table?.counts[s] ?? 0}
            </button>
          ))}
        </div>
        <span class="spacer" />
        <input class="search" type="search" placeholder="Search name, motion, config, #id…" value={search} onInput={(e) => setSearch((e.target as HTMLInputElement).value)} />
        <select aria-label="kind" value={kind} onChange={(e) => setQuery({ kind: (e.target as HTMLSelectElement).value })}>
          <option value="">all kinds</option>
          {(table?.kinds ?? []).map((k) => <option value={k}>{k}</option>)}
        </select>
        <select aria-label="experiment" value={exp} onChange={(e) => setQuery({ experiment: (e.target as HTMLSelectElement).value })}>
          <option value="">all experiments</option>
          {experiments.map((x) => <option value={x.id}>{x.name}</option>)}
        </select>
        <button type="button" disabled={selected.size < 2} onClick={() => go(`/compare?ids=${[...selected].join(",")}`)}>
          Compare {selected.size || ""}
        </button>
        <a class="button primary" href="#/submit">New job</a>
      </div>
      {message && <p class="error" role="alert">{message}</p>}
      {!table ? (
        <p class="muted">Loading…</p>
      ) : (
        <>
          <table class="table jobs">
            <thead>
              <tr>
                <th /><th>Job</th><th>State</th><th class="wide">Progress</th><th>Kind</th><th>Motion</th>
                <th>Experiment</th><th>Created</th><th>Duration</th><th>Attempts</th><th />
              </tr>
            </thead>
            <tbody>
              {table.items.map((j) => (
                <tr key={j.id} class="job-row" data-job={j.id} data-state={j.state} onClick={(e) => {
                  if (!(e.target as HTMLElement).closest("button, input, a")) go(`/jobs/${j.id}`);
                }}>
                  <td><input type="checkbox" aria-label={`select job ${j.id}`} checked={selected.has(j.id)} onChange={() => toggle(j.id)} /></td>
                  <td><a href={`#/jobs/${j.id}`}>#{j.id}</a> {j.name && <span class="muted">{j.name}</span>}</td>
                  <td><StateBadge state={j.state} cancelling={j.cancel_requested} /></td>
                  <td><ProgressBar p={j.progress} state={j.state} /></td>
                  <td>{j.kind}</td>
                  <td>{j.motion ?? ""}</td>
                  <td>{j.experiment_id ? experiments.find((x) => x.id === j.experiment_id)?.name ?? `#${j.experiment_id}` : ""}</td>
                  <td title={j.created_at}>{ago(j.created_at)}</td>
                  <td>{duration(j.run_s)}</td>
                  <td>{j.attempts}/{j.max_attempts}</td>
                  <td class="actions">
                    {(j.state === "queued" || j.state === "running") && (
                      <button type="button" class="danger" disabled={j.cancel_requested} onClick={() => doAct(j, "cancel")}>Cancel</button>
                    )}
                    {(j.state === "failed" || j.state === "cancelled") && <button type="button" onClick={() => doAct(j, "retry")}>Retry</button>}
                    <button type="button" onClick={() => go(`/submit?clone=${j.id}`)}>Clone</button>
                  </td>
                </tr>
              ))}
            </tbody>
          </table>
          {table.items.length === 0 && <p class="muted empty">No job matches. <a href="#/submit">Submit one.</a></p>}
          <div class="pager">
            <button type="button" disabled={page === 0} onClick={() => setQuery({ page: String(page - 1) })}>‹ Newer</button>
            <span>page {page + 1} of {pages} · {table.total.toLocaleString("en")} jobs</span>
            <button type="button" disabled={page + 1 >= pages} onClick={() => setQuery({ page: String(page + 1) })}>Older ›</button>
          </div>
        </>
      )}
    </section>
  );
}
