import { describe, expect, it } from "vitest";
import { axes, centreLine, interp, iqm, polyline } from "../src/groups";

describe("parallel coordinates", () => {
  const space = { lr: { low: 0.001, high: 0.1, log: true }, batch: { choice: [8, 16, 32] } };
  const trials = [
    { number: 0, params: { lr: 0.001, batch: 8 }, state: "complete", value: 2 },
    { number: 1, params: { lr: 0.01, batch: 32 }, state: "complete", value: 4 },
    { number: 2, params: { lr: 0.1, batch: 16 }, state: "running", value: null },
  ];
  const ax = axes(space, trials, "loss");

  it("places log ranges, choices and the objective on [0, 1]", () => {
    expect(ax.map((a) => a.name)).toEqual(["lr", "batch", "loss"]);
    expect(ax[0].place(0.01)).toBeCloseTo(0.5); // halfway in log10
    expect(ax[1].place(16)).toBe(0.5);
    expect(ax[1].place(64)).toBeNull();
    expect(ax[2].place(2)).toBe(0);
    expect(ax[2].place(4)).toBe(1);
    expect(ax[1].ticks.map((t) => t.label)).toEqual(["8", "16", "32"]);
  });

  it("draws a trial through each axis it has a value on", () => {
    expect(polyline(trials[0], ax, 248, 148)).toBe("24.0,124.0 124.0,124.0 224.0,124.0");
    // no objective yet: two points
    expect(polyline(trials[2], ax, 248, 148).split(" ")).toHaveLength(2);
  });
});

describe("group centre lines", () => {
  it("IQM cuts a quarter from each end like trim_mean(0.25)", () => {
    expect(iqm([1, 2, 3, 100])).toBe(2.5);
    expect(iqm([5])).toBe(5);
    expect(iqm([1, 2, 3, 4, 5, 6, 7, 1000])).toBe(4.5);
  });

  it("interpolates and holds the ends", () => {
    expect(interp([0, 10], [0, 100], 2.5)[0]).toBe(25);
    expect(interp([0, 10], [0, 100], -1)[0]).toBe(0);
    expect(interp([0, 10], [0, 100], 11)[0]).toBe(100);
  });

  it("averages runs over the range all of them cover", () => {
    const runs = [
      { x: [0, 10], y: [1, 1] },
      { x: [2, 8], y: [3, 3] },
    ];
    const line = centreLine(runs, "mean", 4);
    expect(line.x).toEqual([2, 4, 6, 8]);
    expect(line.y).toEqual([2, 2, 2, 2]);
  });

  it("takes 20 runs of 100 k points in one pass each", () => {
    const n = 100_000;
    const runs = Array.from({ length: 20 }, (_, j) => {
      const x = new Float64Array(n), y = new Float64Array(n);
      for (let i = 0; i < n; i++) { x[i] = i; y[i] = j + i / n; }
      return { x, y };
    });
    const line = centreLine(runs, "iqm", 200);
    expect(line.x).toHaveLength(200);
    expect(line.y[0]).toBeCloseTo(9.5); // IQM of 0..19 is the mean of 5..14
    expect(line.y[199]).toBeCloseTo(9.5 + (n - 1) / n);
  });
});
