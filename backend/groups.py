"""A group of runs drawn as one curve: at each point of a common x grid (steps, samples or
wall clock), the mean or the interquartile mean (IQM) of the runs' values, with a bootstrap 95 %
confidence band across the runs (scipy.stats.bootstrap, percentile method: with a handful
of seeds BCa's jackknife is unstable). IQM after Agarwal et al. 2021, "Deep RL at the Edge
of the Statistical Precipice": the mean of the middle 50 % of the runs.

The grid spans the x range every run covers (the shortest run ends it), so each point has
all the runs; each run is read downsampled (backend.downsample) and linearly interpolated.
"""

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import stats
from sqlalchemy.orm import Session

from backend.downsample import read_series

Stat = Literal["mean", "iqm"]
Axis = Literal["step", "samples", "wall_time"]
SAMPLES = "samples"  # the metric a training run logs its sample count under


class NoAxis(ValueError):
    """A job of the group does not log what the x axis asks for."""
CONFIDENCE = 0.95


def iqm(values: np.ndarray, axis: int = -1) -> np.ndarray:
    return stats.trim_mean(values, 0.25, axis=axis)


def center(values: np.ndarray, stat: Stat, axis: int = 0) -> np.ndarray:
    return iqm(values, axis=axis) if stat == "iqm" else np.mean(values, axis=axis)


@dataclass
class Band:
    x: list[float]
    center: list[float]
    low: list[float]
    high: list[float]
    runs: int


def band(
    curves: list[tuple[np.ndarray, np.ndarray]],
    stat: Stat = "mean",
    points: int = 200,
    resamples: int = 2000,
    seed: int = 0,
) -> Band:
    """The group curve of `curves` [(x ascending, y)]: runs without points are left out."""
    curves = [(np.asarray(x, float), np.asarray(y, float)) for x, y in curves if len(x)]
    if not curves:
        return Band([], [], [], [], 0)
    lo = max(float(x[0]) for x, _ in curves)
    hi = min(float(x[-1]) for x, _ in curves)
    grid = np.linspace(lo, hi, points) if hi > lo else np.array([lo])
    values = np.stack([np.interp(grid, x, y) for x, y in curves])  # runs × points
    mid = center(values, stat)
    if len(curves) < 2:
        low = high = mid
    else:
        with warnings.catch_warnings():  # identical runs: a degenerate (zero-width) band
            warnings.simplefilter("ignore", stats.DegenerateDataWarning)
            res = stats.bootstrap(
                (values,),
                lambda v, axis: center(v, stat, axis),
                axis=0,
                vectorized=True,
                n_resamples=resamples,
                confidence_level=CONFIDENCE,
                method="percentile",
                rng=np.random.default_rng(seed),
            )
        low, high = res.confidence_interval.low, res.confidence_interval.high
        # a point where every run agrees has no spread: its band is the point itself
        low, high = np.where(np.isnan(low), mid, low), np.where(np.isnan(high), mid, high)
    return Band(grid.tolist(), mid.tolist(), np.asarray(low).tolist(), np.asarray(high).tolist(),
                len(curves))  # fmt: skip


def job_curves(
    s: Session, job_ids: list[int], metric: str, axis: Axis, points: int
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Each job's series read at 4 × the group's points (bucket means: the interpolation
    between them is finer than the grid, and a long series is summed from its rollups)."""
    out = []
    max_points = 4 * points
    for job_id in job_ids:
        series = read_series(s, job_id, metric, None, None, max_points)
        if axis == "samples":  # the run's sample count at each of the metric's steps
            counts = read_series(s, job_id, SAMPLES, None, None, max_points)
            if not counts.step:
                raise NoAxis(f"job {job_id} logs no {SAMPLES!r} metric to draw against")
            x = np.interp(series.step, counts.step, counts.value)
        else:
            x = np.asarray(series.step if axis == "step" else series.wall_time, float)
        y = np.asarray(series.value, float)
        order = np.argsort(x, kind="stable")
        out.append((x[order], y[order]))
    return out
