// Submit a job: a form generated from the kind's JSON schema (GET /api/kinds) with its
// defaults, or pasted YAML; "clone with changes" (#/submit?clone=ID) starts from a job's config.
import { useEffect, useMemo, useState } from "preact/hooks";
import YAML from "yaml";
import type { Experiment, Job, JobTable, Kind, Motion, ShippedPolicy } from "../api";
import { ApiError, get, post } from "../api";
import type { Pickers } from "../components/SchemaForm";
import { SchemaForm } from "../components/SchemaForm";
import type { FormValues } from "../schemaform";
import { buildFields, placeErrors, toConfig, toValues } from "../schemaform";
import { motionOptions, motionReference } from "../motionimport";
import { go } from "../util";

export function SubmitPage({ query }: { query: URLSearchParams }) {
  const cloneId = query.get("clone");
  const [kinds, setKinds] = useState<Kind[] | null>(null);
  const [kind, setKind] = useState(query.get("kind") ?? "");
  const [source, setSource] = useState<Job | null>(null);
  const [values, setValues] = useState<FormValues>({});
  const [name, setName] = useState("");
  const [experiment, setExperiment] = useState("");
  const [experiments, setExperiments] = useState<Experiment[]>([]);
  const [pickers, setPickers] = useState<Pickers>({ motions: [], policies: [] });
  const addMotion = (m: Motion) =>
    setPickers((p) => ({ ...p, motions: [...p.motions.filter((o) => o.value !== motionReference(m)), ...motionOptions([m])] }));
  const [mode, setMode] = useState<"form" | "yaml">("form");
  const [yamlText, setYamlText] = useState("");
  const [errors, setErrors] = useState<Record<string, string>>({});
  const [other, setOther] = useState<string[]>([]);
  const [busy, setBusy] = useState(false);
  const [newExp, setNewExp] = useState<string | null>(null);
  const [expError, setExpError] = useState<string | null>(null);

  const createExperiment = async () => {
    if (!newExp?.trim()) return;
    try {
      const x = await post<Experiment>("/api/experiments", { name: newExp.trim() });
      setExperiments([...experiments, x]);
      setExperiment(String(x.id));
      setNewExp(null);
      setExpError(null);
    } catch (err) {
      setExpError(err instanceof ApiError ? String(err.detail) : String(err));
    }
  };

  useEffect(() => {
    get<Kind[]>("/api/kinds").then((k) => {
      setKinds(k);
      if (!kind && !cloneId) setKind(k.find((x) => x.name === "train")?.name ?? k[0]?.name ?? "");
    });
    get<Experiment[]>("/api/experiments").then(setExperiments);
    Promise.all([
      get<Motion[]>("/api/motions"),
      get<JobTable>("/api/dashboard/jobs?state=succeeded&limit=200"),
      get<ShippedPolicy[]>("/api/policies"),
    ]).then(([motions, runs, shipped]) =>
      setPickers({
        motions: motionOptions(motions),
        policies: [
          // the controllers shipped in policies/, then the stored runs
          ...shipped.filter((p) => !p.problem).map((p) => ({ value: p.reference, label: `shipped ${p.name} (${p.env_id})` })),
          ...runs.items
            .filter((j) => j.kind !== "render" && j.kind !== "synthetic")
            .map((j) => ({ value: `job:${j.id}`, label: `#${j.id} ${j.kind} ${j.name ?? ""} ${j.motion ?? ""}`.trim() })),
        ],
      }),
    );
  }, []);

  useEffect(() => {
    if (!cloneId) return setSource(null);
    get<Job>(`/api/jobs/${cloneId}`).then((j) => {
      setSource(j);
      setKind(j.kind);
      setName(j.name ? `${j.name} (clone)` : "");
      setExperiment(j.experiment_id ? String(j.experiment_id) : "");
    });
  }, [cloneId]);

  const spec = kinds?.find((k) => k.name === kind);
  const fields = useMemo(() => (spec ? buildFields(spec.config_schema) : []), [spec]);
  useEffect(() => {
    if (!spec) return;
    const start = toValues(fields, source && source.kind === spec.name ? source.config : {});
    const motion = query.get("motion"); // from the motion library's "render…" link
    if (motion && !source && "motion" in start) start.motion = motion;
    setValues(start);
    setErrors({});
    setOther([]);
  }, [fields, source]);

  const body = () => ({ kind, config: toConfig(fields, values), name: name || undefined, experiment_id: experiment ? Number(experiment) : undefined });

  const switchMode = (m: "form" | "yaml") => {
    if (m === "yaml") setYamlText(YAML.stringify(body()));
    setMode(m);
  };

  const submit = async (e: Event) => {
    e.preventDefault();
    setBusy(true);
    setErrors({});
    setOther([]);
    try {
      let payload: Record<string, any>;
      if (mode === "yaml") {
        try {
          payload = YAML.parse(yamlText) ?? {};
        } catch (err) {
          setOther([`YAML: ${(err as Error).message}`]);
          return;
        }
        if (typeof payload !== "object" || Array.isArray(payload) || !payload.kind) {
          setOther(["YAML: expected a mapping with kind, config (and optionally name, experiment_id)"]);
          return;
        }
      } else payload = body();
      const job =
        source && mode === "form"
          ? await post<Job>(`/api/jobs/${source.id}/clone`, { overrides: payload.config, name: payload.name, experiment_id: payload.experiment_id })
          : await post<Job>("/api/jobs", payload);
      go(`/jobs/${job.id}`);
    } catch (err) {
      if (err instanceof ApiError) {
        const placed = placeErrors(mode === "form" ? fields : [], err.detail);
        setErrors(placed.byField);
        setOther(placed.other);
      } else setOther([String(err)]);
    } finally {
      setBusy(false);
    }
  };

  if (!kinds) return <p class="muted">Loading…</p>;
  const errorCount = Object.keys(errors).length + other.length;
  return (
    <section class="submit">
      <div class="toolbar">
        <h2>{source ? `Clone job #${source.id} with changes` : "Submit a job"}</h2>
        <span class="spacer" />
        <div class="tabs">
          <button type="button" class={mode === "form" ? "on" : ""} onClick={() => switchMode("form")}>Form</button>
          <button type="button" class={mode === "yaml" ? "on" : ""} onClick={() => switchMode("yaml")}>YAML</button>
        </div>
      </div>
      <form class="card" onSubmit={submit} noValidate>
        {errorCount > 0 && (
          <div class="error" role="alert">
            The API refused this job{Object.keys(errors).length ? `: ${Object.keys(errors).length} field(s) marked below` : ""}.
            {other.map((o) => <div class="mono">{o}</div>)}
          </div>
        )}
        {mode === "form" ? (
          <>
            <div class="field">
              <label for="kind">Kind</label>
              <div class="control">
                <select id="kind" name="kind" value={kind} disabled={!!source} onChange={(e) => setKind((e.target as HTMLSelectElement).value)}>
                  {kinds.map((k) => <option value={k.name}>{k.name}</option>)}
                </select>
                <small class="hint">{spec?.description}</small>
              </div>
            </div>
            <div class="field">
              <label for="jobname">Name</label>
              <div class="control"><input id="jobname" type="text" value={name} placeholder="optional" onInput={(e) => setName((e.target as HTMLInputElement).value)} /></div>
            </div>
            <div class="field">
              <label for="experiment">Experiment</label>
              <div class="control">
                <div class="inline">
                  <select id="experiment" value={experiment} onChange={(e) => setExperiment((e.target as HTMLSelectElement).value)}>
                    <option value="">none</option>
                    {experiments.map((x) => <option value={x.id}>{x.name}</option>)}
                  </select>
                  {newExp === null ? (
                    <button type="button" onClick={() => setNewExp("")}>+ new</button>
                  ) : (
                    <>
                      <input type="text" aria-label="new experiment name" placeholder="experiment name" value={newExp}
                        onInput={(e) => setNewExp((e.target as HTMLInputElement).value)}
                        onKeyDown={(e) => { if (e.key === "Enter") { e.preventDefault(); createExperiment(); } }} />
                      <button type="button" onClick={createExperiment}>Create</button>
                    </>
                  )}
                </div>
                {expError && <small class="field-error">{expError}</small>}
              </div>
            </div>
            <SchemaForm fields={fields} values={values} errors={errors} pickers={{ ...pickers, addMotion }} onChange={(k, v) => setValues((vs) => ({ ...vs, [k]: v }))} />
          </>
        ) : (
          <div class="yaml">
            <p class="hint">Paste a job: <code>kind</code>, <code>config</code>, and optionally <code>name</code>, <code>experiment_id</code> (what <code>mimiclab submit job.yaml</code> reads).</p>
            <textarea name="yaml" rows={24} spellcheck={false} value={yamlText} onInput={(e) => setYamlText((e.target as HTMLTextAreaElement).value)} />
          </div>
        )}
        <div class="form-actions">
          <button class="primary" type="submit" disabled={busy}>{busy ? "Submitting…" : source ? "Submit clone" : "Submit"}</button>
          <a href="#/jobs">Cancel</a>
        </div>
      </form>
    </section>
  );
}
