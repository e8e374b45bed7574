"""Figures and the results table of an offline study folder (`mimic milo study ... --out DIR`).

    python docs/offline/plot.py STUDY_DIR OUT_DIR

writes OUT_DIR/{behaviour,datasets,dynamics,bc,milo}.png (the thesis' Fig. 6.3-6.9 for this
study) and prints one JSON object (last line): per dataset Table 6.1, per method its last
real-env DTW cost and episode length.
"""

import json
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _rows(run: Path) -> list[dict]:
    path = run / "metrics.jsonl"
    if not path.exists():
        return []
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def _series(rows, key):
    pts = [(r["step"], r[key]) for r in rows if key in r]
    return [p[0] for p in pts], [p[1] for p in pts]


def _eval(run: Path, name: str):
    path = run / "eval" / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def main(study: Path, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {"datasets": {}, "methods": {}}
    datasets = [d for d in ("d1", "d2", "d3") if (study / d / "result.json").exists()]

    behaviour = _eval(study / "d1", "behaviour") if datasets else None
    if behaviour:
        # one series per source: a run directory's checkpoints, or a policy file
        sources: dict[str, list] = {}
        for r in behaviour["checkpoints"]:
            path = Path(r["checkpoint"])
            name = path.parent.parent.name if path.parent.name == "checkpoints" else path.name
            sources.setdefault(name, []).append(r)
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
        for a, key, label in ((ax[0], "dtw_cost", "DTW cost"), (ax[1], "length", "length")):
            for name, recs in sources.items():
                it = [r["iteration"] for r in recs]
                mean = [r[key]["mean"] for r in recs]
                std = [r[key]["std"] for r in recs]
                a.errorbar(it, mean, yerr=std, fmt="o-", ms=3, capsize=2, label=name)
            a.set_xlabel("training iteration of the checkpoint (in its run)")
            a.set_ylabel(f"mean {label}")
        if len(sources) > 1:
            ax[0].legend(fontsize=8)
        fig.suptitle("Behaviour checkpoints (thesis Fig. 6.3)")
        fig.tight_layout()
        fig.savefig(out / "behaviour.png", dpi=110)
        plt.close(fig)

    if datasets:
        fig, ax = plt.subplots(1, 2, figsize=(10, 3.5))
        for d in datasets:
            stats = _eval(study / d, "dataset")
            summary["datasets"][d] = {k: stats[k] for k in ("episodes", "transitions",
                                                            "dtw_cost", "length")}  # fmt: skip
            for a, key in ((ax[0], "dtw_cost"), (ax[1], "length")):
                h = stats[f"{key}_histogram"]
                a.stairs(h["counts"], h["edges"], label=d.upper())
                a.set_xlabel(key.replace("_", " "))
                a.set_ylabel("episodes")
        ax[0].legend()
        fig.suptitle("Datasets (thesis Fig. 6.4)")
        fig.tight_layout()
        fig.savefig(out / "datasets.png", dpi=110)
        plt.close(fig)

    dyn = study / "dynamics"
    if (dyn / "result.json").exists():
        rows = _rows(dyn)
        replay = _eval(dyn, "replay")
        fig, ax = plt.subplots(1, 3, figsize=(14, 3.5))
        for key in ("train_loss", "val_loss"):
            ax[0].plot(*_series(rows, key), label=key.replace("_", " "))
        ax[0].set_xlabel("epoch")
        ax[0].set_yscale("log")
        ax[0].legend()
        ax[0].set_title("loss (Fig. 6.6)")
        ax[1].plot(replay["absolute"])
        ax[1].set_title("replay ‖s − ŝ‖₂ (Fig. 6.7a)")
        ax[2].plot(replay["relative"])
        ax[2].set_title("replay ‖s − ŝ‖₂ / ‖s‖₂ (Fig. 6.7b)")
        for a in ax[1:]:
            a.set_xlabel("step of the replay")
            a.set_yscale("log")
        fig.tight_layout()
        fig.savefig(out / "dynamics.png", dpi=110)
        plt.close(fig)
        summary["dynamics"] = json.loads((dyn / "result.json").read_text())
        term = _eval(study / "d2", "termination")
        if term:
            summary["fall_detector"] = term

    for group, names, xlabel, extra in (
        ("bc", ["bc_d1", "bc_d2", "bc_d3"], "epoch", []),
        ("milo", ["milo_rff", "milo_neural"], "MILO iteration",
         [("ipm_return", "IPM return (Fig. 6.8a)"),
          ("model_episode_length", "model episode length (Fig. 6.8b)")]),
    ):  # fmt: skip
        runs = [n for n in names if _rows(study / n)]
        if not runs:
            continue
        panels = [("eval_dtw_cost", "real-env DTW cost"), ("eval_length", "real-env length"),
                  *extra]  # fmt: skip
        fig, ax = plt.subplots(1, len(panels), figsize=(5 * len(panels), 3.5))
        for n in runs:
            rows = _rows(study / n)
            for a, (key, title) in zip(ax, panels, strict=True):
                a.plot(*_series(rows, key), "o-" if key.startswith("eval") else "-", ms=3,
                       label=n)  # fmt: skip
                a.set_title(title)
                a.set_xlabel(xlabel)
            evals = [r for r in rows if "eval_length" in r]
            if evals:
                summary["methods"][n] = {
                    "eval_dtw_cost": evals[-1].get("eval_dtw_cost"),
                    "eval_length": evals[-1]["eval_length"],
                    "best_eval_dtw_cost": min(r.get("eval_dtw_cost", 1e30) for r in evals),
                    "at": evals[-1]["step"],
                }
        ax[0].legend()
        fig.suptitle("BC on D1/D2/D3 (Fig. 6.5)" if group == "bc" else "MILO on D2 (Fig. 6.8-6.9)")
        fig.tight_layout()
        fig.savefig(out / f"{group}.png", dpi=110)
        plt.close(fig)
    return summary


if __name__ == "__main__":
    print(json.dumps(main(Path(sys.argv[1]), Path(sys.argv[2]))))
