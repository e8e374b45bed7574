// The trained controllers in policies/ (shipped and exported: GET /api/policies): each with its
// sidecar's figures, the newest clip a play job made of it, and the jobs to start from it. Play
// and evaluate are submitted at once; a warm-started train job and an offline study (a
// behaviour dataset) open as an editable job first, since they run for long.
import { useEffect, useState } from "preact/hooks";
import YAML from "yaml";
import type { Job, PolicyListing } from "../api";
import { ApiError, blobUrl, get, post } from "../api";
import { bytes, duration, go, num } from "../util";

type Draft = { policy: string; what: string; text: string; error: string | null; busy: boolean };

function pct(v: number | null): string {
  return v === null ? "–" : `${Math.round(100 * v)} %`;
}

function samples(v: number | null | undefined): string {
  return typeof v === "number" && v >= 1e6 ? `${(v / 1e6).toFixed(2)} M` : num(v);
}

/** The API's refusal as lines: a 422's field errors as `config.path: message`. */
function refusal(err: unknown): string {
  if (!(err instanceof ApiError)) return String(err);
  if (Array.isArray(err.detail)) {
    return err.detail
      .map((d: any) => `${(d.loc ?? []).filter((l: unknown) => l !== "body").join(".")}: ${d.msg}`)
      .join("\n");
  }
  return String(err.detail);
}

/** The train job that continues from a policy: the config it was trained with, warm-started. */
function warmStartJob(p: PolicyListing): Record<string, any> {
  const config = { ...(p.metadata?.config ?? {}) };
  config.warm_start = { policy: p.reference, critic_iterations: config.warm_start?.critic_iterations ?? 10 };
  return { kind: "train", name: `warm start from ${p.name}`, config };
}

/** An offline study's first stage: a behaviour dataset rolled out by the policy. */
function offlineJob(p: PolicyListing): Record<string, any> {
  return {
    kind: "dataset",
    name: `offline study of ${p.name}`,
    config: { behaviour: p.reference, transitions: 100000, eval_episodes: 8, horizon: 10 },
  };
}

function Figures({ p }: { p: PolicyListing }) {
  const f = p.figures;
  const hz = p.metadata?.config?.env?.kwargs?.control_hz ?? 30;
  const items: [string, string][] = [
    ["episodes", num(f.episodes ?? null)],
    ["falls", f.falls == null ? "–" : `${f.falls} of ${f.episodes}`],
    ["success rate", pct(f.success_rate ?? null)],
    ["MPJPE", f.mpjpe_mm == null ? "–" : `${num(f.mpjpe_mm)} mm`],
    ["pose error", f.pose_error == null ? "–" : `${num(f.pose_error)} m`],
    ["DTW", f.dtw_cost == null ? "–" : num(Math.round(f.dtw_cost))],
    ["episode", f.episode_length == null ? "–" : `${num(f.episode_length)} steps (${(f.episode_length / hz).toFixed(1)} s)`],
  ];
  return (
    <div class="headline">
      {items.map(([k, v]) => <div class="stat" data-figure={k}><span>{k}</span><b>{v}</b></div>)}
    </div>
  );
}

function PolicyClip({ p }: { p: PolicyListing }) {
  const [video, setVideo] = useState<string | null>(null);
  const [poster, setPoster] = useState<string | undefined>(undefined);
  useEffect(() => {
    if (!p.clip) return;
    const urls: string[] = [];
    blobUrl(p.clip.video_url).then((u) => { urls.push(u); setVideo(u); });
    if (p.clip.poster_url) blobUrl(p.clip.poster_url).then((u) => { urls.push(u); setPoster(u); });
    return () => urls.forEach((u) => URL.revokeObjectURL(u));
  }, [p.clip?.id]);
  if (!p.clip) return <p class="muted no-clip">No clip yet: Play makes one.</p>;
  return (
    <div class="player">
      {video ? <video class="clip-video" src={video} poster={poster} controls muted playsInline loop /> : <div class="video-placeholder">loading…</div>}
      <a class="muted" href={`#/jobs/${p.clip.job_id}?tab=clips`}>from play job #{p.clip.job_id}</a>
    </div>
  );
}

function PolicyCard({ p, onDraft, onMessage }: { p: PolicyListing; onDraft: (d: Draft) => void; onMessage: (m: string) => void }) {
  const m = p.metadata;
  const cfg = m?.config;
  const run = async (kind: string, config: Record<string, any>) => {
    try {
      const job = await post<Job>("/api/jobs", { kind, config, name: `${kind} ${p.name}` });
      go(`/jobs/${job.id}`);
    } catch (err) {
      onMessage(`${kind} ${p.name}: ${refusal(err)}`);
    }
  };
  const draft = (what: string, job: Record<string, any>) =>
    onDraft({ policy: p.name, what, text: YAML.stringify(job), error: null, busy: false });
  const usable = !p.problem;
  return (
    <article class="card policy" data-policy={p.name}>
      <div class="toolbar">
        <h3>{p.name}</h3>
        {cfg?.algo?.name && <span class="chip">{cfg.algo.name}</span>}
        {cfg?.env?.kwargs?.motion && <a class="chip" href={`#/motions/${encodeURIComponent(cfg.env.kwargs.motion)}`}>motion {cfg.env.kwargs.motion}</a>}
        <span class="spacer" />
        <span class="mono muted">{p.reference}</span>
      </div>
      {p.problem ? (
        <p class="error">{p.problem}</p>
      ) : (
        <p class="muted">
          {p.env_id} · seed {m?.seed ?? "–"} · {samples(m?.samples_total ?? m?.samples)} samples ·{" "}
          {duration(m?.wall_time_total_s ?? m?.wall_time_s) || "–"} of training · {bytes(p.size_bytes)}
          {m?.lineage?.length ? ` · warm-started from ${m.lineage.length} earlier run(s)` : ""}
        </p>
      )}
      <Figures p={p} />
      <PolicyClip p={p} />
      <div class="form-actions">
        <button type="button" class="primary" disabled={!usable} onClick={() => run("play", { source: p.reference, seconds: 10 })}>Play</button>
        <button type="button" disabled={!usable} onClick={() => run("evaluate", { source: p.reference, episodes: 16 })}>Evaluate</button>
        <button type="button" disabled={!usable || !cfg} onClick={() => draft("warm start", warmStartJob(p))}>Warm-start training…</button>
        <button type="button" disabled={!usable} onClick={() => draft("offline study", offlineJob(p))}>Offline study…</button>
      </div>
    </article>
  );
}

function DraftEditor({ d, onChange, onClose }: { d: Draft; onChange: (d: Draft) => void; onClose: () => void }) {
  const submit = async () => {
    let job: any;
    try {
      job = YAML.parse(d.text);
    } catch (err) {
      return onChange({ ...d, error: `YAML: ${(err as Error).message}` });
    }
    if (!job || typeof job !== "object" || !job.kind) return onChange({ ...d, error: "expected a mapping with kind and config" });
    onChange({ ...d, busy: true, error: null });
    try {
      const made = await post<Job>("/api/jobs", job);
      onClose();
      go(`/jobs/${made.id}`);
    } catch (err) {
      onChange({ ...d, busy: false, error: refusal(err) });
    }
  };
  return (
    <div class="card draft" role="dialog" aria-label={`${d.what} from ${d.policy}`}>
      <div class="toolbar">
        <h3>{d.what} from {d.policy}</h3>
        <span class="spacer" />
        <span class="muted">the job to submit; change what you like</span>
      </div>
      {d.error && <pre class="error" role="alert">{d.error}</pre>}
      <div class="yaml">
        <textarea name="draft" rows={18} spellcheck={false} value={d.text} onInput={(e) => onChange({ ...d, text: (e.target as HTMLTextAreaElement).value })} />
      </div>
      <div class="form-actions">
        <button type="button" class="primary" disabled={d.busy} onClick={submit}>{d.busy ? "Submitting…" : "Submit"}</button>
        <button type="button" onClick={onClose}>Cancel</button>
      </div>
    </div>
  );
}

export function PoliciesPage() {
  const [policies, setPolicies] = useState<PolicyListing[] | null>(null);
  const [draft, setDraft] = useState<Draft | null>(null);
  const [message, setMessage] = useState<string | null>(null);
  useEffect(() => {
    get<PolicyListing[]>("/api/policies").then(setPolicies).catch((e) => setMessage(String(e.message ?? e)));
  }, []);
  if (!policies) return message ? <p class="error">{message}</p> : <p class="muted">Loading…</p>;
  return (
    <section class="policies">
      <div class="toolbar">
        <h2>Policies</h2>
        <span class="muted">trained controllers in policies/ (shipped, and those exported with <code>mimic policy export</code>); figures from each sidecar's deterministic evaluation</span>
      </div>
      {message && <pre class="error" role="alert">{message}</pre>}
      {draft && <DraftEditor d={draft} onChange={setDraft} onClose={() => setDraft(null)} />}
      {!policies.length && <p class="muted empty">No policies in policies/.</p>}
      <div class="policy-grid" style={{ display: "grid", gridTemplateColumns: "repeat(auto-fill, minmax(560px, 1fr))", gap: "14px", marginTop: "14px" }}>
        {policies.map((p) => <PolicyCard p={p} onDraft={(d) => { setDraft(d); scrollTo(0, 0); }} onMessage={setMessage} />)}
      </div>
    </section>
  );
}
