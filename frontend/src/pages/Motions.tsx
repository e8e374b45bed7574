// The motion library (shipped and uploaded clips), upload with the loader's verdict, and a
// clip in the 3D viewer.
import { useEffect, useState } from "preact/hooks";
import type { Motion, MotionDetail } from "../api";
import { ApiError, get, postForm } from "../api";
import type { Viewer3D as ViewerType } from "../components/Viewer3D";
import { go, num } from "../util";

export function MotionsPage() {
  const [motions, setMotions] = useState<Motion[] | null>(null);
  const [file, setFile] = useState<File | null>(null);
  const [name, setName] = useState("");
  const [error, setError] = useState<string | null>(null);
  const [done, setDone] = useState<string | null>(null);
  const load = () => get<Motion[]>("/api/motions").then(setMotions);
  useEffect(() => {
    load();
  }, []);
  const upload = async (e: Event) => {
    e.preventDefault();
    setError(null);
    setDone(null);
    if (!file) return setError("Choose a motion file first.");
    const form = new FormData();
    form.append("file", file);
    if (name) form.append("name", name);
    try {
      const m = await postForm<Motion>("/api/motions", form);
      setDone(`Uploaded ${m.name}: ${m.num_frames} frames, ${m.duration.toFixed(2)} s. Use it as upload:${m.name}.`);
      load();
    } catch (err) {
      const d = err instanceof ApiError ? err.detail : String(err);
      setError(Array.isArray(d) ? d.map((x: any) => `${(x.loc ?? []).join(".")}: ${x.msg}`).join("; ") : String(d));
    }
  };
  return (
    <section>
      <div class="toolbar"><h2>Motions</h2></div>
      <div class="two-col wide-left">
        <div class="card">
          <table class="table motions">
            <thead><tr><th>Name</th><th>Source</th><th>Frames</th><th>Duration</th><th>Loop</th><th /></tr></thead>
            <tbody>
              {(motions ?? []).map((m) => (
                <tr class="motion-row" data-motion={m.name} onClick={() => go(`/motions/${encodeURIComponent(m.name)}`)}>
                  <td><a href={`#/motions/${encodeURIComponent(m.name)}`}>{m.name}</a></td>
                  <td><span class={`badge ${m.source === "shipped" ? "s-queued" : "s-running"}`}>{m.source}</span></td>
                  <td>{m.num_frames}</td><td>{num(m.duration)} s</td><td>{m.loop}</td>
                  <td><a href={`#/submit?kind=render&motion=${encodeURIComponent(m.source === "uploaded" ? `upload:${m.name}` : m.name)}`} onClick={(e) => e.stopPropagation()}>render…</a></td>
                </tr>
              ))}
            </tbody>
          </table>
        </div>
        <form class="card upload" onSubmit={upload}>
          <h3>Upload a clip</h3>
          <p class="hint">A DeepMimic motion file (JSON: Loop, Frames of duration, root position, rotations). The loader checks it and says what is wrong.</p>
          <label for="motionfile">File</label>
          <input id="motionfile" type="file" accept=".txt,.json" onChange={(e) => setFile((e.target as HTMLInputElement).files?.[0] ?? null)} />
          <label for="motionname">Name (optional)</label>
          <input id="motionname" type="text" placeholder="from the file name" value={name} onInput={(e) => setName((e.target as HTMLInputElement).value)} />
          <button class="primary" type="submit">Upload</button>
          {error && <p class="error upload-error" role="alert">{error}</p>}
          {done && <p class="ok">{done}</p>}
        </form>
      </div>
    </section>
  );
}

export function MotionPage({ name }: { name: string }) {
  const [m, setM] = useState<MotionDetail | null>(null);
  const [error, setError] = useState<string | null>(null);
  // three.js is loaded only when a viewer is opened: the other pages stay light
  const [Viewer, setViewer] = useState<typeof ViewerType | null>(null);
  useEffect(() => {
    import("../components/Viewer3D").then((mod) => setViewer(() => mod.Viewer3D));
  }, []);
  useEffect(() => {
    setM(null);
    get<MotionDetail>(`/api/motions/${encodeURIComponent(name)}`).then(setM, (e) => setError(String(e.message ?? e)));
  }, [name]);
  if (error) return <p class="error">{error}</p>;
  if (!m) return <p class="muted">Loading {name}…</p>;
  return (
    <section>
      <div class="toolbar">
        <h2><a href="#/motions">Motions</a> / {m.name}</h2>
        <span class="badge s-queued">{m.source}</span>
        <span class="muted">{m.num_frames} frames · {m.duration.toFixed(2)} s · loop {m.loop} · {m.joint_names.length} joints, shown at {m.fps} Hz</span>
      </div>
      <div class="card">{Viewer ? <Viewer frames={m.frames} parents={m.parents} fps={m.fps} label={m.name} /> : <p class="muted">Loading the viewer…</p>}</div>
    </section>
  );
}
