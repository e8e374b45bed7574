"""Learning curves of training run directories as PNGs (for the README's "Learning results").

    .venv/bin/python docs/learning/plot.py OUT.png RUN_DIR [RUN_DIR ...] [--title T]
        [--max-wall-s S]   (only the first S seconds of each run: compare at equal wall-clock)

Each run contributes its metrics.jsonl (episode return and length, and for the humanoid
envs the training episodes' pose error and DTW cost) against samples and wall-clock hours,
and its eval/*.json records (deterministic policy) as markers.
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import FuncFormatter  # noqa: E402

PANELS = [
    ("episode_return", "episode return (training)", "return"),
    ("episode_length", "episode length, steps (training)", "length"),
    ("episode_pose_error", "pose error, m (training episodes)", "pose_error"),
    ("episode_dtw_cost", "DTW cost (training episodes)", "dtw_cost"),
    ("style_reward_mean", "AMP style reward per step", "-"),
]


def _rows(run: Path) -> list[dict]:
    return [json.loads(line) for line in (run / "metrics.jsonl").read_text().splitlines() if line]


def _evals(run: Path) -> list[dict]:
    out = []
    for path in sorted((run / "eval").glob("*.json")):
        rec = json.loads(path.read_text())
        if "samples" in rec:
            out.append(rec)
    return sorted(out, key=lambda r: r["samples"])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--title", default="")
    ap.add_argument("--max-wall-s", type=float, default=None)
    args = ap.parse_args()
    runs = [Path(r) for r in args.runs]
    data = {r: (_rows(r), _evals(r)) for r in runs}
    if args.max_wall_s is not None:
        for r, (rows, evals) in data.items():
            rows = [row for row in rows if row["wall_time"] <= args.max_wall_s]
            last = rows[-1]["samples"] if rows else 0
            data[r] = (rows, [e for e in evals if e["samples"] <= last])
    panels = [p for p in PANELS if any(p[0] in row for rows, _ in data.values() for row in rows)]
    colour = {r: f"C{i}" for i, r in enumerate(runs)}
    longest = max(r["wall_time"] for rows, _ in data.values() for r in rows) / 3600
    scale, unit = (1.0, "hours") if longest >= 0.5 else (60.0, "minutes")
    fig, axes = plt.subplots(len(panels), 2, figsize=(10, 2.6 * len(panels)), squeeze=False)
    for i, (key, label, eval_key) in enumerate(panels):
        for run, (rows, evals) in data.items():
            pts = [(r["samples"], r["wall_time"] / 3600, r[key]) for r in rows if key in r]
            if not any(p[2] for p in pts):  # absent, or all zero (an AMP env's own reward)
                continue
            samples, hours, values = zip(*pts, strict=True)
            line = axes[i, 0].plot(samples, values, lw=0.8, color=colour[run])[0]
            axes[i, 1].plot([h * scale for h in hours], values, lw=0.8, color=line.get_color())
            ev = [(e["samples"], e[eval_key]["mean"]) for e in evals if eval_key in e]
            if ev:
                xs, ys = zip(*ev, strict=True)
                axes[i, 0].plot(xs, ys, "o", ms=4, color=line.get_color())
        axes[i, 0].set_ylabel(label, fontsize=8)
        axes[i, 0].set_xlabel("samples")
        axes[i, 0].xaxis.set_major_formatter(FuncFormatter(lambda x, _: f"{x / 1e6:g} M"))
        axes[i, 1].set_xlabel(f"wall-clock {unit} (2 shared CPU cores)")
        for ax in axes[i]:
            ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color=colour[r], label=r.name) for r in runs]
    handles.append(plt.Line2D([], [], color="k", marker="o", ls="", label="deterministic eval"))
    fig.legend(handles=handles, loc="upper right", fontsize=7)
    fig.suptitle(args.title)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
