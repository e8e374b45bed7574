// One job: headline figures, grouped live curves, clips on a timeline, events, log, config and
// checkpoints.
import { useEffect, useMemo, useRef, useState } from "preact/hooks";
import YAML from "yaml";
import type { Checkpoint, Clip, EvalRecord, Job } from "../api";
import { blobUrl, download, follow, get, getText, metrics, seriesNames } from "../api";
import type { Line } from "../components/Chart";
import { Chart } from "../components/Chart";
import type { Series, XAxis } from "../series";
import { GROUPS, appendPoint, chartOrder, ema, emptySeries, groupOf, interpolate, stack, xValues } from "../series";
import { PALETTE, ago, bytes, duration, go, motionOf, num } from "../util";
import { ProgressBar, StateBadge, act } from "./Jobs";
import { Report } from "./Report";

export const MAX_POINTS = 1000;
const TABS = ["curves", "clips", "report", "events", "log", "config", "checkpoints"] as const;
// evaluation summaries drawn as markers on the training curve of the same quantity
const EVAL_OF: Record<string, string> = {
  episode_length: "length",
  episode_pose_error: "pose_error",
  episode_dtw_cost: "dtw_cost",
  episode_return: "return",
};

// the tab a job page opens on: the one with something to show for its kind (a play or render
// job makes a clip and logs no curves; an evaluation writes its record)
const OPENS_ON: Record<string, (typeof TABS)[number]> = { play: "clips", render: "clips", evaluate: "report" };

function pct(v: number | null): string {
  return v === null ? "–" : `${Math.round(100 * v)} %`;
}

function last(s: Series | undefined): number | null {
  return s && s.value.length ? s.value[s.value.length - 1] : null;
}

/** Live series of a job: the bucketed history, then every new row from the stream. */
function useLiveSeries(id: number) {
  const store = useRef(new Map<string, Series>());
  const [version, setVersion] = useState(0);
  const [loaded, setLoaded] = useState(false);
  useEffect(() => {
    store.current = new Map();
    setLoaded(false);
    const abort = new AbortController();
    let pending = false;
    const bump = () => {
      if (pending) return;
      pending = true;
      requestAnimationFrame(() => {
        pending = false;
        setVersion((v) => v + 1);
      });
    };
    (async () => {
      const { last_id } = await get<{ last_id: number }>(`/api/jobs/${id}/metrics/cursor`);
      const series = await metrics(id, await seriesNames(id), MAX_POINTS);
      store.current = new Map(series.map((s) => [s.name, s]));
      setLoaded(true);
      bump();
      await follow(id, last_id, {
        metric: (p) => {
          const s = store.current.get(p.name) ?? emptySeries(p.name);
          store.current.set(p.name, appendPoint(s, p, MAX_POINTS));
          bump();
        },
      }, abort.signal);
    })().catch(() => undefined);
    return () => abort.abort();
  }, [id]);
  return { series: store.current, version, loaded };
}

function Headline({ job, series, evals }: { job: Job; series: Map<string, Series>; evals: EvalRecord[] }) {
  const finals = job.result?.eval as Record<string, { mean: number }> | undefined;
  const records = [...evals.map((e) => e.summary), ...(finals ? [Object.fromEntries(Object.entries(finals).map(([k, v]) => [k, v?.mean]))] : [])];
  const best = (k: string, pick: (a: number, b: number) => number) => {
    const vs = records.map((r) => r[k]).filter((v): v is number => Number.isFinite(v));
    return vs.length ? vs.reduce((a, b) => pick(a, b)) : null;
  };
  const samples = series.get("samples");
  // a run that counts no samples (synthetic, offline stages) shows its steps instead
  const steps = Math.max(-Infinity, ...[...series.values()].map((s) => s.step[s.step.length - 1] ?? -Infinity));
  const lastWall = Math.max(0, ...[...series.values()].map((s) => s.wall_time[s.wall_time.length - 1] ?? 0));
  const items: [string, string][] = samples
    ? [["samples", num(last(samples))], ["samples/s", num(last(series.get("samples_per_s")))]]
    : Number.isFinite(steps)
      ? [["steps", num(steps)], ["steps/s", lastWall > 0 ? num(steps / lastWall) : "–"]]
      : [];
  if (records.length || job.kind === "train" || job.kind === "evaluate") {
    items.push(
      ["best eval length", num(best("length", Math.max))],
      // the field's tracking metrics (PHC / ProtoMotions) beside DeepMimic's
      ["best success rate", pct(best("success", Math.max))],
      ["best MPJPE mm", num(best("mpjpe_mm", Math.min))],
      ["best pose error", num(best("pose_error", Math.min))],
      ["best DTW", num(best("dtw_cost", Math.min))],
    );
  }
  items.push(["run time", duration(job.run_s) || "–"]);
  return (
    <div class="headline">
      <div class="stat"><span>state</span><StateBadge state={job.state} cancelling={job.cancel_requested} /></div>
      {items.map(([k, v]) => <div class="stat" data-stat={k}><span>{k}</span><b>{v}</b></div>)}
      <div class="stat grow"><span>progress</span><ProgressBar p={job.progress} state={job.state} /></div>
    </div>
  );
}

function Curves({ series, evals, loaded }: { series: Map<string, Series>; evals: EvalRecord[]; loaded: boolean }) {
  const [axis, setAxis] = useState<XAxis>("iteration");
  const [smooth, setSmooth] = useState(0);
  const [log, setLog] = useState(false);
  const [bands, setBands] = useState(true);
  const samples = series.get("samples");
  const names = [...series.keys()].sort(chartOrder);
  if (loaded && names.length === 0) return <p class="muted empty">No metrics logged yet.</p>;
  const lines = (s: Series, color: string): Line[] => {
    const x = xValues(s, axis, samples);
    const banded = bands && s.n.some((n) => n > 1);
    const main: Line = { label: s.name, color, x, y: ema(s.value, smooth), lo: banded ? s.min : undefined, hi: banded ? s.max : undefined };
    // smoothed: the raw curve stays visible, faint, behind it
    return smooth > 0 ? [{ label: "raw", color: `${color}55`, x, y: s.value }, main] : [main];
  };
  const evalMarkers = (s: Series, quantity: string): Line | null => {
    const pts = evals.filter((e) => Number.isFinite(e.summary[quantity]) && e.iteration !== null);
    if (!pts.length) return null;
    const x = pts.map((e) => {
      if (axis === "iteration") return e.iteration!;
      if (axis === "samples") return e.samples ?? (samples ? interpolate(samples.step, samples.value, e.iteration!) : null);
      return interpolate(s.step, s.wall_time, e.iteration!);
    });
    return { label: `eval ${quantity}`, color: "#111827", x, y: pts.map((e) => e.summary[quantity]), markers: true };
  };
  return (
    <>
      <div class="toolbar sticky">
        <label>x axis{" "}
          <select aria-label="x axis" value={axis} onChange={(e) => setAxis((e.target as HTMLSelectElement).value as XAxis)}>
            <option value="iteration">iteration</option>
            <option value="samples" disabled={!samples}>samples</option>
            <option value="wall_time">wall clock</option>
          </select>
        </label>
        <label>smoothing{" "}
          <input type="range" aria-label="smoothing" min={0} max={0.99} step={0.01} value={smooth} onInput={(e) => setSmooth(Number((e.target as HTMLInputElement).value))} />
          <span class="mono">{smooth.toFixed(2)}</span>
        </label>
        <label><input type="checkbox" checked={log} onChange={() => setLog(!log)} /> log scale</label>
        <label><input type="checkbox" checked={bands} onChange={() => setBands(!bands)} /> min/max bands</label>
      </div>
      {GROUPS.map((g) => {
        const members = names.filter((n) => groupOf(n) === g.key);
        if (!members.length) return null;
        if (g.stacked) {
          const ss = members.map((n) => series.get(n)!);
          const aligned = ss.every((s) => s.step.length === ss[0].step.length);
          const ys = aligned ? stack(ss.map((s) => ema(s.value, smooth))) : ss.map((s) => ema(s.value, smooth));
          const lines = ss.map((s, i): Line => ({ label: s.name.replace(/^reward\//, ""), color: PALETTE[i % PALETTE.length], x: xValues(s, axis, samples), y: ys[i], fill: aligned }));
          return (
            <div class="group-block" data-group={g.key}>
              <h3>{g.title}</h3>
              <div class="charts one"><Chart title="reward terms" lines={lines} log={log} xKind={axis} height={240} /></div>
            </div>
          );
        }
        return (
          <div class="group-block" data-group={g.key}>
            <h3>{g.title}</h3>
            <div class="charts">
              {members.map((n) => {
                const s = series.get(n)!;
                const drawn = lines(s, "#2563eb");
                const marks = EVAL_OF[n] ? evalMarkers(s, EVAL_OF[n]) : null;
                if (marks) drawn.push(marks);
                return <Chart title={n} lines={drawn} log={log} xKind={axis} />;
              })}
            </div>
          </div>
        );
      })}
    </>
  );
}

function clipIteration(c: Clip): number | null {
  const m = c.name.match(/(\d+)$/);
  return m ? Number(m[1]) : null;
}

// state: the job's; the list is read again when it changes (a running job's clips land at its end)
export function Clips({ jobId, state }: { jobId: number; state: string }) {
  const [clips, setClips] = useState<Clip[] | null>(null);
  const [index, setIndex] = useState(0);
  const [video, setVideo] = useState<string | null>(null);
  const [posters, setPosters] = useState<Record<string, string>>({});
  useEffect(() => {
    get<Clip[]>(`/api/jobs/${jobId}/clips`).then((cs) => {
      const sorted = [...cs].sort((a, b) => (clipIteration(a) ?? -1) - (clipIteration(b) ?? -1));
      setClips(sorted);
      setIndex(sorted.length - 1);
      for (const c of sorted) if (c.poster_url) blobUrl(c.poster_url).then((u) => setPosters((p) => ({ ...p, [c.id]: u })));
    });
  }, [jobId, state]);
  const clip = clips?.[index];
  useEffect(() => {
    if (!clip) return;
    let url: string | null = null;
    blobUrl(clip.video_url).then((u) => setVideo((url = u)));
    return () => url && URL.revokeObjectURL(url);
  }, [clip?.id]);
  if (!clips) return <p class="muted">Loading…</p>;
  if (!clips.length) {
    const waiting = state === "queued" || state === "running";
    return <p class="muted empty">No clips yet. {waiting ? "They appear here when the job has made them." : "A training run gets one per evaluation checkpoint; a render or play job, one."}</p>;
  }
  return (
    <div class="clips">
      <div class="player card">
        {video ? <video class="clip-video" src={video} controls muted playsInline loop poster={clip && posters[clip.id]} /> : <div class="video-placeholder">loading…</div>}
        <div class="clip-meta">
          <b>{clip?.name}</b>
          {clip && clipIteration(clip) !== null && <span>iteration {clipIteration(clip)}</span>}
          <span class="muted">{clip && bytes(clip.size)} · the translucent figure, where drawn, is the reference motion</span>
        </div>
      </div>
      {clips.length > 1 && (
        <div class="timeline">
          <input type="range" aria-label="clip timeline" min={0} max={clips.length - 1} value={index} onInput={(e) => setIndex(Number((e.target as HTMLInputElement).value))} />
          <div class="posters">
            {clips.map((c, i) => (
              <button type="button" class={`poster ${i === index ? "on" : ""}`} onClick={() => setIndex(i)} title={c.name}>
                {posters[c.id] ? <img src={posters[c.id]} alt={c.name} /> : <span class="noposter" />}
                <span>{clipIteration(c) ?? c.name}</span>
              </button>
            ))}
          </div>
        </div>
      )}
    </div>
  );
}

function Log({ job }: { job: Job }) {
  const [text, setText] = useState<string | null>(null);
  useEffect(() => {
    const load = () => getText(`/api/jobs/${job.id}/log`).then(setText);
    load();
    if (job.state !== "running") return;
    const t = setInterval(load, 3000);
    return () => clearInterval(t);
  }, [job.id, job.state]);
  return <pre class="log">{text === null ? "loading…" : text || "(empty: the log is read where the API shares the workers' disk)"}</pre>;
}

function Checkpoints({ jobId }: { jobId: number }) {
  const [rows, setRows] = useState<Checkpoint[] | null>(null);
  useEffect(() => {
    get<Checkpoint[]>(`/api/jobs/${jobId}/checkpoints`).then(setRows);
  }, [jobId]);
  if (!rows) return <p class="muted">Loading…</p>;
  if (!rows.length) return <p class="muted empty">No checkpoints.</p>;
  return (
    <table class="table">
      <thead><tr><th>Step</th><th>File</th><th>Size</th><th>SHA-256</th><th>Created</th><th /></tr></thead>
      <tbody>
        {rows.map((c) => (
          <tr>
            <td>{c.step}</td><td class="mono">{c.filename}</td><td>{bytes(c.size)}</td>
            <td class="mono" title={c.sha256}>{c.sha256.slice(0, 12)}…</td><td>{ago(c.created_at)}</td>
            <td><button type="button" onClick={() => download(c.download_url, `job${jobId}_${c.filename}`)}>Download</button></td>
          </tr>
        ))}
      </tbody>
    </table>
  );
}

export function JobPage({ id, query }: { id: number; query: URLSearchParams }) {
  const [job, setJob] = useState<Job | null>(null);
  const [missing, setMissing] = useState<string | null>(null);
  const [evals, setEvals] = useState<EvalRecord[]>([]);
  const [message, setMessage] = useState<string | null>(null);
  const tab = (query.get("tab") ?? (job && OPENS_ON[job.kind]) ?? "curves") as (typeof TABS)[number];
  const { series, version, loaded } = useLiveSeries(id);

  useEffect(() => {
    let live = true;
    const load = () =>
      get<Job>(`/api/jobs/${id}`)
        .then((j) => live && setJob(j))
        .catch((e) => live && setMissing(String(e.message ?? e)));
    const loadEvals = () => get<EvalRecord[]>(`/api/jobs/${id}/evals`).then((e) => live && setEvals(e));
    load();
    loadEvals();
    const t = setInterval(() => {
      load();
      loadEvals();
    }, 2000);
    return () => {
      live = false;
      clearInterval(t);
    };
  }, [id]);
  const yamlConfig = useMemo(() => (job ? YAML.stringify(job.config) : ""), [job?.id, job?.config]);

  if (missing && !job) return <p class="error">{missing}</p>;
  if (!job) return <p class="muted">Loading…</p>;
  const motion = motionOf(job.config);
  const doAct = async (what: "cancel" | "retry") => setMessage(await act(job, what));
  return (
    <section class="job" data-version={version}>
      <div class="toolbar">
        <h2>Job #{job.id}: {job.kind}{job.name ? ` · ${job.name}` : ""}</h2>
        {motion && <a class="chip" href={`#/motions/${encodeURIComponent(motion)}`}>motion {motion}</a>}
        {job.source_job_id && <a class="chip" href={`#/jobs/${job.source_job_id}`}>cloned from #{job.source_job_id}</a>}
        <span class="spacer" />
        {(job.state === "queued" || job.state === "running") && (
          <button type="button" class="danger" disabled={job.cancel_requested} onClick={() => doAct("cancel")}>{job.cancel_requested ? "Cancelling…" : "Cancel"}</button>
        )}
        {(job.state === "failed" || job.state === "cancelled") && <button type="button" onClick={() => doAct("retry")}>Retry</button>}
        <button type="button" onClick={() => go(`/submit?clone=${job.id}`)}>Clone with changes</button>
        <button type="button" onClick={() => go(`/compare?ids=${job.id}`)}>Compare…</button>
      </div>
      {message && <p class="error" role="alert">{message}</p>}
      <Headline job={job} series={series} evals={evals} />
      {job.error && <pre class="error job-error">{job.error}</pre>}
      <div class="tabs">
        {TABS.map((t) => <a href={`#/jobs/${job.id}?tab=${t}`} class={tab === t ? "on" : ""}>{t}</a>)}
      </div>
      {tab === "curves" && <Curves series={series} evals={evals} loaded={loaded} />}
      {tab === "clips" && <Clips jobId={job.id} state={job.state} />}
      {tab === "report" && <Report job={job} evals={evals} />}
      {tab === "events" && (
        <table class="table events">
          <thead><tr><th>When</th><th>Event</th><th>Attempt</th><th>Message</th></tr></thead>
          <tbody>
            {(job.events ?? []).map((e) => (
              <tr class={`ev-${e.type}`}><td title={e.at}>{ago(e.at)}</td><td><span class={`badge e-${e.type}`}>{e.type}</span></td><td>{e.attempt}</td><td class="mono">{e.message}</td></tr>
            ))}
          </tbody>
        </table>
      )}
      {tab === "log" && <Log job={job} />}
      {tab === "config" && (
        <div class="config">
          <div class="toolbar">
            <span class="muted">The resolved configuration (defaults filled in, references made files).</span>
            <span class="spacer" />
            <button type="button" onClick={() => {
              const url = URL.createObjectURL(new Blob([YAML.stringify({ kind: job.kind, config: job.config })], { type: "text/yaml" }));
              const a = document.createElement("a");
              a.href = url;
              a.download = `job${job.id}.yaml`;
              a.click();
            }}>Download YAML</button>
          </div>
          <pre class="log">{yamlConfig}</pre>
        </div>
      )}
      {tab === "checkpoints" && <Checkpoints jobId={job.id} />}
    </section>
  );
}
