// MimicLab dashboard: #/ lists jobs, #/jobs/ID shows one with a live chart and its clips.

import { Clip, Job, MetricEvent, Series, Unauthorized, blobUrl, follow, get, post, setToken, token } from "./api.js";
import { drawChart } from "./chart.js";

const MAX_POINTS = 600;
const main = document.querySelector("main")!;
let teardown: (() => void) | null = null;

function h(tag: string, attrs: Record<string, string> = {}, ...children: (Node | string)[]): HTMLElement {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, v);
  node.append(...children);
  return node;
}

function progress(job: Job): string {
  const { done, total, unit } = job.progress;
  if (done == null || !total) return "";
  return `${Math.round((100 * done) / total)}% (${done}/${total} ${unit ?? ""})`;
}

function askToken(message: string): void {
  const input = h("input", { type: "password", placeholder: "mlt_...", size: "50" }) as HTMLInputElement;
  const form = h("form", {}, h("p", {}, message), input, h("button", { type: "submit" }, "Use token"));
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    setToken(input.value.trim());
    route();
  });
  main.replaceChildren(
    h("h2", {}, "Sign in"),
    form,
    h("p", { class: "hint" }, "Create one with: mimiclab token create --name me"),
  );
}

async function jobList(): Promise<void> {
  const page = await get<{ items: Job[]; total: number }>("/api/jobs?limit=100");
  const rows = page.items.map((j) =>
    h(
      "tr",
      {},
      h("td", {}, h("a", { href: `#/jobs/${j.id}` }, String(j.id))),
      h("td", {}, j.kind),
      h("td", {}, j.name ?? ""),
      h("td", { class: `state ${j.state}` }, j.state + (j.cancel_requested && j.state === "running" ? " (cancelling)" : "")),
      h("td", {}, progress(j)),
      h("td", {}, String(j.attempts)),
      h("td", {}, new Date(j.created_at).toLocaleString()),
    ),
  );
  const head = ["id", "kind", "name", "state", "progress", "attempts", "created"].map((c) => h("th", {}, c));
  main.replaceChildren(
    h("h2", {}, `Jobs (${page.total})`),
    h("table", { class: "jobs" }, h("thead", {}, h("tr", {}, ...head)), h("tbody", {}, ...rows)),
  );
  const timer = setInterval(() => route(), 3000);
  teardown = () => clearInterval(timer);
}

async function jobDetail(id: number): Promise<void> {
  const job = await get<Job>(`/api/jobs/${id}`);
  const state = h("span", { class: `state ${job.state}` }, job.state);
  const cancel = h("button", {}, "Cancel");
  cancel.addEventListener("click", async () => {
    await post(`/api/jobs/${id}/cancel`);
    route();
  });
  const charts = h("div", { class: "charts" });
  const clips = h("div", { class: "clips" });
  const events = h("ol", { class: "events" }, ...(job.events ?? []).map((e) =>
    h("li", {}, `${new Date(e.at).toLocaleTimeString()} ${e.type}`, e.message ? ` — ${e.message}` : ""),
  ));
  main.replaceChildren(
    h("p", {}, h("a", { href: "#/" }, "← jobs")),
    h("h2", {}, `Job ${job.id}: ${job.kind}${job.name ? ` (${job.name})` : ""} `, state),
    h("p", {}, `attempts ${job.attempts}/${job.max_attempts} · ${progress(job)} · worker ${job.worker_id ?? "—"}`),
    ...(job.error ? [h("pre", { class: "error" }, job.error)] : []),
    ...(["queued", "running"].includes(job.state) ? [cancel] : []),
    h("h3", {}, "Metrics"),
    charts,
    h("h3", {}, "Clips"),
    clips,
    h("details", {}, h("summary", {}, "Config"), h("pre", {}, JSON.stringify(job.config, null, 2))),
    h("details", { open: "" }, h("summary", {}, "Events"), events),
  );

  // the chart starts from the downsampled history and grows with the live stream
  const initial = await get<{ series: Series[] }>(`/api/jobs/${id}/metrics?max_points=${MAX_POINTS}`);
  const series = new Map<string, Series>(initial.series.map((s) => [s.name, s]));
  const boxes = new Map<string, HTMLElement>();
  const redraw = (name: string) => {
    let box = boxes.get(name);
    if (!box) {
      charts.querySelector(".hint")?.remove();
      box = h("figure", {}, h("figcaption", {}, name), h("div"));
      boxes.set(name, box);
      charts.append(box);
    }
    drawChart(box.lastElementChild!, name, series.get(name)!);
  };
  if (!series.size) charts.append(h("p", { class: "hint" }, "none yet"));
  series.forEach((_, name) => redraw(name));
  const lastStep = new Map([...series].map(([n, s]) => [n, s.step.length ? s.step[s.step.length - 1] : -Infinity]));
  const pending = new Set<string>();
  const onMetric = (m: MetricEvent) => {
    let s = series.get(m.name);
    if (!s) {
      s = { name: m.name, count: 0, downsampled: false, step: [], value: [], min: [], max: [] };
      series.set(m.name, s);
    }
    if (m.step <= (lastStep.get(m.name) ?? -Infinity)) return; // already in the history
    lastStep.set(m.name, m.step);
    s.step.push(m.step);
    s.value.push(m.value);
    s.min.push(m.value);
    s.max.push(m.value);
    pending.add(m.name);
  };
  const frame = setInterval(() => {
    pending.forEach(redraw);
    pending.clear();
  }, 250);
  const stop = follow(id, onMetric, (st) => {
    state.textContent = st;
    state.className = `state ${st}`;
    if (!["queued", "running"].includes(st)) showClips(id, clips);
  });
  teardown = () => {
    stop();
    clearInterval(frame);
  };
  showClips(id, clips);
}

async function showClips(id: number, target: HTMLElement): Promise<void> {
  const list = await get<Clip[]>(`/api/jobs/${id}/clips`);
  if (!list.length) {
    target.replaceChildren(h("p", { class: "hint" }, "none yet"));
    return;
  }
  const figures = await Promise.all(
    list.map(async (c) => {
      const video = h("video", { controls: "", preload: "metadata", width: "480" }) as HTMLVideoElement;
      if (c.poster_url) video.poster = await blobUrl(c.poster_url);
      video.src = await blobUrl(c.video_url);
      return h("figure", {}, video, h("figcaption", {}, `${c.name} (${(c.size / 1024).toFixed(0)} KiB)`));
    }),
  );
  target.replaceChildren(...figures);
}

async function route(): Promise<void> {
  teardown?.();
  teardown = null;
  // a sign-in link (#token=...&next=/jobs/3): keep the token, drop it from the address bar
  const link = location.hash.match(/^#token=([^&]+)(?:&next=(.*))?$/);
  if (link) {
    setToken(decodeURIComponent(link[1]));
    history.replaceState(null, "", `#${link[2] ?? "/"}`);
  }
  if (!token()) return askToken("Paste an API token to use the dashboard.");
  const m = location.hash.match(/^#\/jobs\/(\d+)/);
  try {
    await (m ? jobDetail(Number(m[1])) : jobList());
  } catch (e) {
    if (e instanceof Unauthorized) {
      setToken(null);
      askToken("That token was refused; paste another.");
    } else {
      main.replaceChildren(h("pre", { class: "error" }, String(e)));
    }
  }
}

document.querySelector("#signout")!.addEventListener("click", () => {
  setToken(null);
  route();
});
window.addEventListener("hashchange", route);
route();
