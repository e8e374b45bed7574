import { describe, expect, it } from "vitest";
import { appendPoint, configDiff, ema, emptySeries, groupOf, halve, interpolate, stack, xValues } from "../src/series";
import type { Series } from "../src/series";
import { SseParser } from "../src/sse";
import { logTickLabel, tickLabel } from "../src/ticks";

function series(steps: number[], values: number[]): Series {
  const s = emptySeries("m");
  s.step = steps.slice();
  s.wall_time = steps.map((x) => x * 0.5);
  s.value = values.slice();
  s.min = values.slice();
  s.max = values.slice();
  s.n = steps.map(() => 1);
  s.count = steps.length;
  return s;
}

describe("bucketing", () => {
  it("halves by weighted pairs, keeping level and extremes", () => {
    const s = series([0, 1, 2, 3, 4], [1, 3, 10, -2, 7]);
    s.n = [1, 3, 1, 1, 2];
    const h = halve(s);
    expect(h.step).toEqual([(0 * 1 + 1 * 3) / 4, 2.5, 4]);
    expect(h.value).toEqual([(1 + 9) / 4, 4, 7]);
    expect(h.min).toEqual([1, -2, 7]);
    expect(h.max).toEqual([3, 10, 7]);
    expect(h.n).toEqual([4, 2, 2]);
    expect(h.downsampled).toBe(true);
  });

  it("appends live points and re-buckets past twice the budget", () => {
    let s = series([], []);
    for (let i = 0; i < 9; i++) s = appendPoint(s, { name: "m", step: i, wall_time: i, value: i }, 4);
    expect(s.step.length).toBeLessThanOrEqual(8);
    expect(s.n.reduce((a, b) => a + b, 0)).toBe(9); // no row lost
    expect(Math.min(...s.min)).toBe(0);
    expect(Math.max(...s.max)).toBe(8);
  });

  it("a re-logged step replaces what was shown from it on (a resumed run)", () => {
    let s = series([1, 2, 3, 4], [1, 2, 3, 4]);
    s = appendPoint(s, { name: "m", step: 3, wall_time: 9, value: 30 }, 100);
    expect(s.step).toEqual([1, 2, 3]);
    expect(s.value).toEqual([1, 2, 30]);
  });
});

describe("smoothing", () => {
  it("is the identity at weight 0 and debiased otherwise", () => {
    expect(ema([1, 2, 3], 0)).toEqual([1, 2, 3]);
    const out = ema([4, 4, 4], 0.9) as number[];
    out.forEach((v) => expect(v).toBeCloseTo(4, 12)); // no pull toward 0 at the start
    const step = ema([0, 10], 0.5) as number[];
    expect(step[1]).toBeCloseTo((0.5 * 0 * 0.5 + 0.5 * 10) / (1 - 0.25), 12);
  });

  it("keeps gaps", () => {
    expect(ema([1, null, 3], 0.5)[1]).toBeNull();
  });
});

describe("x axis", () => {
  it("reads samples at each step off the samples series", () => {
    const loss = series([0, 1, 2], [5, 4, 3]);
    const samples = series([0, 2], [0, 2048]);
    expect(xValues(loss, "samples", samples)).toEqual([0, 1024, 2048]);
    expect(xValues(loss, "iteration")).toEqual([0, 1, 2]);
    expect(xValues(loss, "wall_time")).toEqual([0, 0.5, 1]);
    expect(xValues(loss, "samples")).toEqual([null, null, null]);
  });

  it("interpolates and clamps", () => {
    expect(interpolate([0, 10], [0, 100], 2.5)).toBe(25);
    expect(interpolate([0, 10], [0, 100], -1)).toBe(0);
    expect(interpolate([0, 10], [0, 100], 11)).toBe(100);
    expect(interpolate([], [], 1)).toBeNull();
  });
});

describe("groups and compare", () => {
  it("puts metrics in the groups a researcher looks for", () => {
    expect(groupOf("episode_pose_error")).toBe("imitation");
    expect(groupOf("episode_return")).toBe("returns");
    expect(groupOf("reward/pose")).toBe("reward");
    expect(groupOf("time/update_us")).toBe("throughput");
    expect(groupOf("kl")).toBe("optim");
    expect(groupOf("disc_accuracy")).toBe("disc");
    expect(groupOf("samples_per_s")).toBe("throughput");
    expect(groupOf("whatever")).toBe("other");
  });

  it("stacks series bottom first", () => {
    expect(stack([[1, 2], [10, null], [100, 200]])).toEqual([[1, 2], [11, null], [111, 202]]);
  });

  it("lists only the config keys that differ", () => {
    const rows = configDiff([
      { algo: { name: "ppo", gamma: 0.95 }, seed: 0, hidden: [16] },
      { algo: { name: "ppo", gamma: 0.99 }, seed: 0, hidden: [32], extra: 1 },
    ]);
    expect(rows).toEqual([
      { key: "algo.gamma", values: [0.95, 0.99] },
      { key: "extra", values: [undefined, 1] },
      { key: "hidden", values: [[16], [32]] },
    ]);
  });
});

describe("server-sent events", () => {
  it("parses events split across chunks, skipping comments", () => {
    const p = new SseParser();
    expect(p.feed("retry: 2000\n\nid: 7\nevent: met")).toEqual([]);
    const got = p.feed('ric\ndata: {"a":1}\n\n: keep-alive\n\nevent: end\ndata: {}\n\n');
    expect(got).toEqual([
      { id: "7", event: "metric", data: '{"a":1}' },
      { id: undefined, event: "end", data: "{}" },
    ]);
    expect(p.lastId).toBe("7");
  });
});


describe("tick labels", () => {
  it("carry the decimals the spacing needs", () => {
    expect(tickLabel(-44.1512, 0.0002)).toBe("-44.1512");
    expect(tickLabel(0.25, 0.05)).toBe("0.25");
    expect(tickLabel(585, 5)).toBe("585");
    expect(tickLabel(3000, 500)).toBe("3000");
    expect(tickLabel(750000, 250000)).toBe("750k");
    expect(tickLabel(1500000, 500000)).toBe("1.5M");
    expect(tickLabel(null, 1)).toBe("");
  });

  it("read powers on a log axis", () => {
    expect(logTickLabel(0.01)).toBe("0.01");
    expect(logTickLabel(0.0001)).toBe("1e-4");
    expect(logTickLabel(100000)).toBe("100k");
  });
});
