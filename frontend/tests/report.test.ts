import { describe, expect, it } from "vitest";
import { describeRecord, trajectoryOf } from "../src/report";

describe("evaluation record -> report blocks", () => {
  it("finds facts, summaries, histograms, curves and tables, nested ones too", () => {
    const blocks = describeRecord({
      episodes: 40,
      env: "walk",
      dtw_cost: { mean: 1.5, std: 0.5, min: 1, max: 3 },
      length_histogram: { counts: [1, 2, 3], edges: [0, 1, 2, 3] },
      replay: { relative: [0.1, 0.2, 0.4], trajectories: 2 },
      checkpoints: [{ iteration: 10, dtw: 2.5, rows: [1] }, { iteration: 20, kept: true }],
      empty: [],
    });
    expect(blocks.map((b) => b.type)).toEqual(["scalars", "stats", "histogram", "scalars", "curve", "table"]);
    expect(blocks[0]).toEqual({ type: "scalars", rows: [["episodes", 40], ["env", "walk"]] });
    expect(blocks[1]).toEqual({ type: "stats", rows: [{ key: "dtw_cost", mean: 1.5, std: 0.5, min: 1, max: 3 }] });
    expect(blocks[4]).toEqual({ type: "curve", key: "replay.relative", values: [0.1, 0.2, 0.4] });
    expect(blocks[3]).toEqual({ type: "scalars", rows: [["replay.trajectories", 2]] });
    expect(blocks[5]).toMatchObject({ type: "table", key: "checkpoints", columns: ["iteration", "dtw", "kept"] });
  });

  it("does not take a mismatched histogram for one", () => {
    const blocks = describeRecord({ h: { counts: [1, 2], edges: [0, 1] } });
    expect(blocks.some((b) => b.type === "histogram")).toBe(false);
  });
});


describe("a stored evaluation trajectory", () => {
  const frame = [[0, 1, 0], [0, 0.5, 0]];
  it("is taken when its frames match its skeleton, and kept out of the tables", () => {
    const record = { trajectory: { fps: 30, parents: [-1, 0], frames: [frame, frame], reference: [frame] }, length: { mean: 2 } };
    expect(trajectoryOf(record)).toEqual({ fps: 30, parents: [-1, 0], frames: [frame, frame], reference: [frame] });
    expect(describeRecord(record).map((b) => b.type)).toEqual(["stats"]);
  });

  it("is refused when a frame has the wrong number of joints", () => {
    expect(trajectoryOf({ trajectory: { fps: 30, parents: [-1, 0, 1], frames: [frame] } })).toBeNull();
    expect(trajectoryOf({ trajectory: { fps: 30, parents: [-1, 0], frames: [frame], reference: [[[0, 0]]] } })?.reference).toBeUndefined();
  });
});
