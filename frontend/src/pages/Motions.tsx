// The motion library (shipped clips, uploaded clips, imported BVH files), upload and import
// with the API's verdict, and a clip in the 3D viewer (an import beside its source skeleton,
// with its quality report).
import { useEffect, useMemo, useState } from "preact/hooks";
import type { ImportReport, Motion, MotionDetail } from "../api";
import { get } from "../api";
import { MotionUpload } from "../components/MotionUpload";
import type { Viewer3D as ViewerType } from "../components/Viewer3D";
import { BESIDE, motionReference, pdTrackingText, reportRows, shifted } from "../motionimport";
import { go, num } from "../util";

export function MotionsPage() {
  const [motions, setMotions] = useState<Motion[] | null>(null);
  const load = () => get<Motion[]>("/api/motions").then(setMotions);
  useEffect(() => {
    load();
  }, []);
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
                  <td><span class={`badge ${m.source === "shipped" ? "s-queued" : m.source === "imported" ? "s-succeeded" : "s-running"}`}>{m.source}</span></td>
                  <td>{m.num_frames}</td><td>{num(m.duration)} s</td><td>{m.loop}</td>
                  <td><a href={`#/submit?kind=render&motion=${encodeURIComponent(motionReference(m))}`} onClick={(e) => e.stopPropagation()}>render…</a></td>
                </tr>
              ))}
            </tbody>
          </table>
        </div>
        <MotionUpload idPrefix="motion" onUploaded={load} />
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
  const source = useMemo(() => (m?.source_skeleton ? shifted(m.source_skeleton.frames, BESIDE) : undefined), [m]);
  if (error) return <p class="error">{error}</p>;
  if (!m) return <p class="muted">Loading {name}…</p>;
  return (
    <section>
      <div class="toolbar">
        <h2><a href="#/motions">Motions</a> / {m.name}</h2>
        <span class="badge s-queued">{m.source}</span>
        <span class="muted">{m.num_frames} frames · {m.duration.toFixed(2)} s · loop {m.loop} · {m.joint_names.length} joints, shown at {m.fps} Hz</span>
      </div>
      <div class="card">
        {Viewer ? (
          <Viewer frames={m.frames} parents={m.parents} fps={m.fps} label={m.name} ghost={source} ghostParents={m.source_skeleton?.parents} ghostLabel="BVH source" />
        ) : (
          <p class="muted">Loading the viewer…</p>
        )}
      </div>
      {m.import_report && <ImportReportCard r={m.import_report} />}
    </section>
  );
}

const cell = (v: number | null) => (v === null ? "" : num(v));

function ImportReportCard({ r }: { r: ImportReport }) {
  const hinge = r.max_middle_hinge;
  return (
    <div class="card import-report">
      <h3>Import report</h3>
      <p class="muted">
        {r.source.file}: {r.source.joints} joints, {r.source.frames} frames at {num(1 / r.source.frame_time_s)} Hz · map {r.source.skeleton_map} · units {r.source.units} · up {r.source.up} · scale {num(r.source.scale)}
      </p>
      <table class="table report-summary">
        <tbody>
          <tr><th>Position error (vs scaled source)</th><td>{num(r.position_error_m.mean * 100)} cm mean, {num(r.position_error_m.max * 100)} cm max</td></tr>
          <tr><th>Foot skate at contact</th><td>{num(r.feet.skate_cm_per_frame.mean)} cm/frame mean, {num(r.feet.skate_cm_per_frame.max)} max (before clean-up {num(r.feet_before_cleanup.skate_cm_per_frame.mean)})</td></tr>
          <tr><th>Ground penetration</th><td>{num(r.feet.penetration_cm)} cm, {r.feet.frames_below_ground} frames below ground (before clean-up {num(r.feet_before_cleanup.penetration_cm)} cm)</td></tr>
          <tr><th>Max middle hinge (Euler singularity at 90°)</th><td>{num(hinge.deg)}°{hinge.joint ? ` at ${hinge.joint}, frame ${hinge.frame}` : ""}</td></tr>
          <tr><th>Loop</th><td>{r.clip.loop} (detected {r.clip.loop_detected}; first/last pose {num(r.clip.first_last_mean_rotation_deg)}° apart)</td></tr>
          <tr><th>PD-tracking check</th><td>{pdTrackingText(r.pd_tracking)}</td></tr>
        </tbody>
      </table>
      <table class="table report-joints">
        <thead><tr><th>Joint</th><th>Error mean (cm)</th><th>Error max (cm)</th><th>Hinge residual mean (°)</th><th>Hinge residual max (°)</th></tr></thead>
        <tbody>
          {reportRows(r).map((row) => (
            <tr data-joint={row.joint}><td>{row.joint}</td><td>{cell(row.error_mean_cm)}</td><td>{cell(row.error_max_cm)}</td><td>{cell(row.hinge_mean_deg)}</td><td>{cell(row.hinge_max_deg)}</td></tr>
          ))}
        </tbody>
      </table>
    </div>
  );
}
