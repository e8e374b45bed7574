import { useEffect, useState } from "preact/hooks";
import type { Worker } from "../api";
import { get } from "../api";
import { ago, bytes } from "../util";

export function WorkersPage() {
  const [workers, setWorkers] = useState<Worker[] | null>(null);
  const [now, setNow] = useState(Date.now());
  useEffect(() => {
    let live = true;
    const load = () => get<Worker[]>("/api/workers").then((w) => live && (setWorkers(w), setNow(Date.now())));
    load();
    const t = setInterval(load, 3000);
    return () => {
      live = false;
      clearInterval(t);
    };
  }, []);
  if (!workers) return <p class="muted">Loading…</p>;
  return (
    <section>
      <div class="toolbar"><h2>Workers</h2><span class="muted">refreshed every 3 s; a heartbeat older than 30 s is flagged stale</span></div>
      {workers.length === 0 && <p class="muted">No worker has registered yet. Start one with <code>mimiclab worker</code> (or <code>mimiclab serve</code>).</p>}
      <table class="table jobs">
        <thead>
          <tr><th>Worker</th><th>Host</th><th>PID</th><th>State</th><th>Queues</th><th>Device</th><th>Memory</th><th>Slots</th><th>Running</th><th>Started</th><th>Last heartbeat</th></tr>
        </thead>
        <tbody>
          {workers.map((w) => {
            const stale = now - Date.parse(w.heartbeat_at.endsWith("Z") ? w.heartbeat_at : `${w.heartbeat_at}Z`) > 30_000;
            return (
              <tr class="worker-row">
                <td class="mono">{w.id}</td>
                <td>{w.hostname}</td>
                <td class="mono">{w.pid}</td>
                <td><span class={`badge ${w.state === "online" && !stale ? "s-succeeded" : "s-cancelled"}`}>{stale && w.state === "online" ? "stale" : w.state}</span></td>
                <td class="worker-queues">{w.queues.join(", ")}</td>
                <td class="worker-device">{w.device ?? "–"}</td>
                <td>{w.memory_bytes ? bytes(w.memory_bytes) : "–"}</td>
                <td>{w.running_jobs.length} / {w.concurrency}</td>
                <td>{w.running_jobs.map((j) => <a href={`#/jobs/${j}`} class="chip">#{j}</a>)}</td>
                <td>{ago(w.started_at, now)}</td>
                <td>{ago(w.heartbeat_at, now)}</td>
              </tr>
            );
          })}
        </tbody>
      </table>
    </section>
  );
}
