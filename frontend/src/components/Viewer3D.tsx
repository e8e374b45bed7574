// A capsule figure of a clip's joint positions (GET /api/motions/NAME: [frame][joint] = x, y, z
// with y up, and each joint's parent) over a ground grid: play/pause, scrub, speed.
import { useEffect, useRef, useState } from "preact/hooks";
import * as THREE from "three";

interface Props {
  frames: number[][][];
  parents: number[];
  fps: number;
  label?: string;
  /** a second figure drawn translucent beside the first (an evaluation's reference motion) */
  ghost?: number[][][];
  /** the second figure's own skeleton (default: the first's), e.g. an imported BVH's source */
  ghostParents?: number[];
  ghostLabel?: string;
}

const UP = new THREE.Vector3(0, 1, 0);
const RADIUS = 0.045;

export function Viewer3D({ frames, parents, fps, label, ghost, ghostParents, ghostLabel = "reference" }: Props) {
  const box = useRef<HTMLDivElement>(null);
  const api = useRef<{ show: (f: number) => void } | null>(null);
  const [frame, setFrame] = useState(0);
  const [playing, setPlaying] = useState(false);
  const [speed, setSpeed] = useState(1);
  const clock = useRef({ t: 0, last: 0 });

  useEffect(() => {
    const el = box.current!;
    const width = el.clientWidth || 640, height = 420;
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(Math.min(devicePixelRatio, 2));
    renderer.setSize(width, height);
    el.appendChild(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color("#f4f6fa");
    const camera = new THREE.PerspectiveCamera(40, width / height, 0.05, 100);
    scene.add(new THREE.HemisphereLight("#ffffff", "#8a8f99", 2.2));
    const sun = new THREE.DirectionalLight("#ffffff", 1.6);
    sun.position.set(3, 6, 4);
    scene.add(sun);
    // ground grid: 1 m cells (a repeated texture: thin GL lines vanish on software renderers)
    const cell = document.createElement("canvas");
    cell.width = cell.height = 128;
    const g = cell.getContext("2d")!;
    g.fillStyle = "#e6ebf2";
    g.fillRect(0, 0, 128, 128);
    g.strokeStyle = "#8f9bb0";
    g.lineWidth = 4;
    g.strokeRect(0, 0, 128, 128);
    const texture = new THREE.CanvasTexture(cell);
    texture.wrapS = texture.wrapT = THREE.RepeatWrapping;
    texture.repeat.set(40, 40);
    texture.anisotropy = renderer.capabilities.getMaxAnisotropy();
    texture.colorSpace = THREE.SRGBColorSpace;
    const grid = new THREE.Mesh(new THREE.PlaneGeometry(40, 40), new THREE.MeshStandardMaterial({ map: texture, roughness: 1 }));
    grid.rotation.x = -Math.PI / 2;
    scene.add(grid);

    const figure = (bones: number[], color: string, jointColor: string, opacity: number) => {
      const transparent = opacity < 1;
      const bone = new THREE.MeshStandardMaterial({ color, roughness: 0.55, transparent, opacity });
      const jointMat = new THREE.MeshStandardMaterial({ color: jointColor, roughness: 0.5, transparent, opacity });
      const capsules: (THREE.Mesh | null)[] = bones.map((p) =>
        p < 0 ? null : new THREE.Mesh(new THREE.CapsuleGeometry(RADIUS, 1, 4, 12), bone),
      );
      const joints = bones.map(() => new THREE.Mesh(new THREE.SphereGeometry(RADIUS * 1.25, 14, 10), jointMat));
      for (const c of capsules) if (c) scene.add(c);
      for (const j of joints) scene.add(j);
      return { bones, capsules, joints };
    };
    const main = figure(parents, "#3b6fd8", "#1f3f86", 1);
    const shadow = ghost ? figure(ghostParents ?? parents, "#f59e0b", "#b45309", 0.45) : null;
    const a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3();
    const pose = (fig: ReturnType<typeof figure>, p: number[][]) => {
      p.forEach((q, i) => fig.joints[i].position.set(q[0], q[1], q[2]));
      fig.bones.forEach((parent, i) => {
        const c = fig.capsules[i];
        if (!c) return;
        a.fromArray(p[parent]);
        b.fromArray(p[i]);
        d.subVectors(b, a);
        const len = d.length();
        c.position.addVectors(a, b).multiplyScalar(0.5);
        c.quaternion.setFromUnitVectors(UP, len > 1e-6 ? d.normalize() : UP);
        // the unit capsule's cylinder is 1 long: scale it to the bone, keep the caps round
        c.scale.set(1, Math.max(len - 2 * RADIUS, 1e-3), 1);
      });
    };

    const show = (f: number) => {
      const k = Math.max(0, Math.min(frames.length - 1, f));
      const current = frames[k];
      pose(main, current);
      if (shadow && ghost) pose(shadow, ghost[Math.min(k, ghost.length - 1)]);
      const root = current[0];
      camera.position.set(root[0] + 1.9, 1.35, root[2] + 2.5);
      camera.lookAt(root[0], 0.75, root[2]);
      // the floor follows the figure in whole cells, so the grid appears fixed
      grid.position.set(Math.round(root[0]), 0, Math.round(root[2]));
      renderer.render(scene, camera);
    };
    api.current = { show };
    show(0);
    return () => {
      renderer.dispose();
      el.removeChild(renderer.domElement);
      api.current = null;
    };
  }, [frames, parents, ghost, ghostParents]);

  useEffect(() => api.current?.show(frame), [frame, frames]);

  useEffect(() => {
    if (!playing) return;
    let raf = 0;
    clock.current = { t: frame / fps, last: performance.now() };
    const tick = (now: number) => {
      const c = clock.current;
      c.t += ((now - c.last) / 1000) * speed;
      c.last = now;
      setFrame(Math.floor(c.t * fps) % frames.length);
      raf = requestAnimationFrame(tick);
    };
    raf = requestAnimationFrame(tick);
    return () => cancelAnimationFrame(raf);
  }, [playing, speed, frames]);

  return (
    <div class="viewer">
      <div ref={box} class="viewer-canvas" data-frame={frame} />
      <div class="viewer-controls">
        <button type="button" class="primary" onClick={() => setPlaying(!playing)}>{playing ? "Pause" : "Play"}</button>
        <input
          type="range"
          class="scrub"
          aria-label="frame"
          min={0}
          max={frames.length - 1}
          value={frame}
          onInput={(e) => {
            setPlaying(false);
            setFrame(Number((e.target as HTMLInputElement).value));
          }}
        />
        <span class="mono">{(frame / fps).toFixed(2)} s / {((frames.length - 1) / fps).toFixed(2)} s</span>
        <label>
          speed{" "}
          <select value={speed} onChange={(e) => setSpeed(Number((e.target as HTMLSelectElement).value))}>
            {[0.25, 0.5, 1, 2].map((s) => <option value={s}>{s}×</option>)}
          </select>
        </label>
        {label && <span class="muted">{label}</span>}
        {ghost && <span class="legend-ghost">■ {ghostLabel}</span>}
      </div>
    </div>
  );
}
