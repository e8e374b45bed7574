import { describe, expect, it } from "vitest";
import type { ImportReport, Motion } from "../src/api";
import { BVH_DEFAULTS, motionOptions, motionReference, pdTrackingText, reportRows, shifted, uploadFields } from "../src/motionimport";

const motion = (name: string, source: string): Motion => ({ name, source, id: null, num_frames: 39, duration: 1.2666, loop: "wrap" });

describe("motion library", () => {
  it("names shipped clips by name, uploads and imports as upload:NAME", () => {
    expect(motionReference(motion("walk", "shipped"))).toBe("walk");
    expect(motionReference(motion("mine", "uploaded"))).toBe("upload:mine");
    expect(motionReference(motion("take", "imported"))).toBe("upload:take");
    expect(motionOptions([motion("take", "imported")])).toEqual([{ value: "upload:take", label: "imported · 39 frames · 1.27 s" }]);
  });

  it("sends the import options for a BVH file only, blank ones left out", () => {
    const options = { ...BVH_DEFAULTS, skeleton: "cmu", fps: " " };
    expect(uploadFields("take.BVH", " mine ", options)).toEqual([
      ["name", "mine"],
      ["skeleton", "cmu"],
      ["units", "auto"],
      ["up", "auto"],
      ["loop", "auto"],
    ]);
    expect(uploadFields("jump.txt", "", options)).toEqual([]);
  });
});

describe("source skeleton and report", () => {
  it("shifts every joint of every frame, leaving the input alone", () => {
    const frames = [[[0, 1, 2], [1, 1, 1]], [[2, 0, 0]]];
    expect(shifted(frames, [0.5, 0, -1])).toEqual([[[0.5, 1, 1], [1.5, 1, 0]], [[2.5, 0, -1]]]);
    expect(frames[0][0]).toEqual([0, 1, 2]);
  });

  it("makes one row per joint: position error in cm, hinge residual in degrees", () => {
    const stats = { mean: 0, max: 0 };
    const foot = { skate_cm_per_frame: stats, contact_frames: { right: 1, left: 1 }, penetration_cm: 0, frames_below_ground: 0 };
    const report: ImportReport = {
      source: { file: "t.bvh", frames: 2, frame_time_s: 0.01, joints: 3, skeleton_map: "cmu", units: "cm", up: "+z", scale: 1 },
      clip: { frames: 2, frame_time_s: 0.03, duration_s: 0.03, loop: "none", loop_detected: "none", first_last_mean_rotation_deg: 40 },
      position_error_m: { mean: 0.01, max: 0.02, per_joint: { neck: { mean: 0.01234, max: 0.02 }, right_knee: { mean: 0.005, max: 0.0101 } } },
      feet_before_cleanup: foot,
      feet: foot,
      hinge_residual_deg: { right_knee: { mean: 1.234, max: 4.5 }, left_elbow: { mean: 0, max: 0.001 } },
      max_middle_hinge: { deg: 30, joint: "chest", frame: 1 },
      pd_tracking: null,
    };
    expect(reportRows(report)).toEqual([
      { joint: "neck", error_mean_cm: 1.23, error_max_cm: 2, hinge_mean_deg: null, hinge_max_deg: null },
      { joint: "right_knee", error_mean_cm: 0.5, error_max_cm: 1.01, hinge_mean_deg: 1.23, hinge_max_deg: 4.5 },
      { joint: "left_elbow", error_mean_cm: null, error_max_cm: null, hinge_mean_deg: 0, hinge_max_deg: 0 },
    ]);
  });
  it("words the PD-tracking check: figures, the reason it did not run, or off", () => {
    const pd = { episodes: 2, horizon_s: 3, time_to_fall_s: 0.9667, fall_rate: 1, pose_error_m: 0.1859, dtw_cost: 67.5991 };
    expect(pdTrackingText(pd)).toBe("0.97 s to fall (of 3 s), fall rate 1.00, pose error 0.186 m, DTW cost 67.6, over 2 episodes");
    expect(pdTrackingText({ error: "the check did not finish within 0.05 s" })).toBe("not run: the check did not finish within 0.05 s");
    expect(pdTrackingText(null)).toContain("motion_check_timeout_s is 0");
  });
});
