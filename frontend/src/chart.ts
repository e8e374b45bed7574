// A small SVG line chart: one series' mean line over its min/max band (server buckets).

const SVG = "http://www.w3.org/2000/svg";
const W = 640;
const H = 220;
const PAD = { left: 56, right: 12, top: 12, bottom: 28 };

export interface Points {
  step: number[];
  value: number[];
  min: number[];
  max: number[];
}

function el(name: string, attrs: Record<string, string | number>): SVGElement {
  const node = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) node.setAttribute(k, String(v));
  return node;
}

function fmt(v: number): string {
  return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-2 && v !== 0) ? v.toExponential(2) : v.toPrecision(4);
}

export function drawChart(target: Element, title: string, p: Points): void {
  target.replaceChildren();
  const svg = el("svg", { viewBox: `0 0 ${W} ${H}`, class: "chart", role: "img" });
  svg.appendChild(el("title", {})).textContent = title;
  const n = p.step.length;
  if (n === 0) {
    svg.appendChild(el("text", { x: W / 2, y: H / 2, "text-anchor": "middle" })).textContent =
      "no points yet";
    target.appendChild(svg);
    return;
  }
  const x0 = p.step[0];
  const x1 = Math.max(p.step[n - 1], x0 + 1);
  let y0 = Math.min(...p.min);
  let y1 = Math.max(...p.max);
  if (y1 - y0 < 1e-12) [y0, y1] = [y0 - 1, y1 + 1];
  const sx = (x: number) => PAD.left + ((x - x0) / (x1 - x0)) * (W - PAD.left - PAD.right);
  const sy = (y: number) => H - PAD.bottom - ((y - y0) / (y1 - y0)) * (H - PAD.top - PAD.bottom);

  const band = p.step.map((s, i) => `${sx(s)},${sy(p.max[i])}`);
  const lower = p.step.map((s, i) => `${sx(s)},${sy(p.min[i])}`).reverse();
  svg.appendChild(el("polygon", { points: [...band, ...lower].join(" "), class: "band" }));
  svg.appendChild(
    el("polyline", { points: p.step.map((s, i) => `${sx(s)},${sy(p.value[i])}`).join(" "), class: "line" }),
  );
  for (const [y, label] of [[y0, fmt(y0)], [y1, fmt(y1)]] as [number, string][]) {
    svg.appendChild(el("text", { x: PAD.left - 6, y: sy(y) + 4, "text-anchor": "end" })).textContent = label;
  }
  for (const [x, anchor] of [[x0, "start"], [x1, "end"]] as [number, string][]) {
    svg.appendChild(el("text", { x: sx(x), y: H - 8, "text-anchor": anchor })).textContent = `step ${Math.round(x)}`;
  }
  svg.appendChild(el("rect", { x: PAD.left, y: PAD.top, width: W - PAD.left - PAD.right, height: H - PAD.top - PAD.bottom, class: "frame" }));
  target.appendChild(svg);
}
