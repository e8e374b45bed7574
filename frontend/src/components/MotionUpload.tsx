// Upload a motion: a DeepMimic clip file, or a BVH file the API retargets onto the humanoid
// (its import options appear once a .bvh is chosen). On the Motions page it is a form of its
// own; in the Submit form's motion picker it sits inside that form, so it is a plain block.
import { useState } from "preact/hooks";
import type { Motion } from "../api";
import { ApiError, postForm } from "../api";
import type { BvhOptions } from "../motionimport";
import { BVH_CHOICES, BVH_DEFAULTS, isBvh, motionReference, uploadFields } from "../motionimport";

interface Props {
  idPrefix: string;
  onUploaded: (m: Motion) => void;
  /** inside another form: no <form> of its own (forms do not nest) */
  nested?: boolean;
}

function explain(err: unknown): string {
  const d = err instanceof ApiError ? err.detail : String(err);
  return Array.isArray(d) ? d.map((x: any) => `${(x.loc ?? []).join(".")}: ${x.msg}`).join("; ") : String(d);
}

export function MotionUpload({ idPrefix, onUploaded, nested }: Props) {
  const [file, setFile] = useState<File | null>(null);
  const [name, setName] = useState("");
  const [options, setOptions] = useState<BvhOptions>(BVH_DEFAULTS);
  const [error, setError] = useState<string | null>(null);
  const [done, setDone] = useState<string | null>(null);
  const [busy, setBusy] = useState(false);
  const bvh = file !== null && isBvh(file.name);

  const upload = async (e?: Event) => {
    e?.preventDefault();
    setError(null);
    setDone(null);
    if (!file) return setError("Choose a motion file first.");
    const form = new FormData();
    form.append("file", file);
    for (const [k, v] of uploadFields(file.name, name, options)) form.append(k, v);
    setBusy(true);
    try {
      const m = await postForm<Motion>("/api/motions", form);
      const verb = m.source === "imported" ? "Imported" : "Uploaded";
      setDone(`${verb} ${m.name}: ${m.num_frames} frames, ${m.duration.toFixed(2)} s. Use it as ${motionReference(m)}.`);
      onUploaded(m);
    } catch (err) {
      setError(explain(err));
    } finally {
      setBusy(false);
    }
  };

  const choice = (k: keyof typeof BVH_CHOICES, title: string) => (
    <label class="bvh-option">
      {title}{" "}
      <select id={`${idPrefix}-${k}`} value={options[k]} onChange={(e) => setOptions({ ...options, [k]: (e.target as HTMLSelectElement).value })}>
        {BVH_CHOICES[k].map((o) => <option value={o}>{o}</option>)}
      </select>
    </label>
  );
  const body = (
    <>
      <label for={`${idPrefix}file`}>File</label>
      <input id={`${idPrefix}file`} type="file" accept=".txt,.json,.bvh" onChange={(e) => setFile((e.target as HTMLInputElement).files?.[0] ?? null)} />
      <label for={`${idPrefix}name`}>Name (optional)</label>
      <input id={`${idPrefix}name`} type="text" placeholder="from the file name" value={name} onInput={(e) => setName((e.target as HTMLInputElement).value)} />
      {bvh && (
        <fieldset class="bvh-options">
          <legend>BVH import</legend>
          {choice("skeleton", "skeleton")}
          <label class="bvh-option">
            fps{" "}
            <input id={`${idPrefix}-fps`} type="text" inputMode="decimal" class="num" value={options.fps} onInput={(e) => setOptions({ ...options, fps: (e.target as HTMLInputElement).value })} />
          </label>
          {choice("units", "units")}
          {choice("up", "up axis")}
          {choice("loop", "loop")}
          <small class="hint">Retargeted onto the humanoid; the motion's page shows the quality report. The server also runs the physics (open-loop PD-tracking) check on it, a few seconds.</small>
        </fieldset>
      )}
      {nested ? (
        <button type="button" onClick={() => upload()} disabled={busy}>{busy ? "Uploading…" : bvh ? "Import" : "Upload"}</button>
      ) : (
        <button class="primary" type="submit" disabled={busy}>{busy ? "Uploading…" : bvh ? "Import" : "Upload"}</button>
      )}
      {error && <p class="error upload-error" role="alert">{error}</p>}
      {done && <p class="ok upload-done">{done}</p>}
    </>
  );
  if (nested) return <div class="upload nested-upload">{body}</div>;
  return (
    <form class="card upload" onSubmit={upload}>
      <h3>Upload a clip or import a BVH</h3>
      <p class="hint">A DeepMimic motion file (JSON: Loop, Frames of duration, root position, rotations), or a BVH file to retarget onto the humanoid (CMU, Mixamo, LAFAN1 or the humanoid's own joint names). The API checks it and says what is wrong.</p>
      {body}
    </form>
  );
}
