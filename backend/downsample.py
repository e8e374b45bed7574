"""Metric series read at no more than max_points points, aggregated in the database.

Each point is a bucket of consecutive steps: its mean step, mean wall time, mean value, min,
max and row count n, so a chart keeps the curve's level and its extremes (the min/max band).

A range of span = hi - lo + 1 steps with more than max_points rows is cut on a grid of width
g aligned to 0, bucket(step) = floor(step / g):
- when some rollup width w (backend.metricstore) satisfies w * max_points <= span, g is a
  multiple k * w of the largest such w, so every grid bucket is a union of whole rollup
  buckets and is summed from the rollups (exact), plus the raw rows of the range's two ragged
  ends; k is the smallest that yields at most max_points buckets;
- otherwise (fewer than 64 * max_points steps) g = ceil(span / max_points) over the raw rows.
"""

import math

from sqlalchemy import func, select, text
from sqlalchemy.orm import Session

from backend.metricstore import ROLLUP_WIDTHS, floordiv
from backend.models import Metric
from backend.schemas import MetricSeries

EMPTY = {"step": [], "wall_time": [], "value": [], "min": [], "max": [], "n": []}


def _buckets(lo: int, hi: int, g: int) -> int:
    return hi // g - lo // g + 1


def _grid(lo: int, hi: int, unit: int, max_points: int) -> int:
    g = unit * max(1, math.ceil((hi - lo + 1) / (max_points * unit)))
    while _buckets(lo, hi, g) > max_points:
        g += unit
    return g


def read_series(
    s: Session, job_id: int, name: str, start: int | None, end: int | None, max_points: int
) -> MetricSeries:
    cond = [Metric.job_id == job_id, Metric.name == name]
    if start is not None:
        cond.append(Metric.step >= start)
    if end is not None:
        cond.append(Metric.step <= end)
    # separate MIN and MAX: each is one index probe, together they would scan
    lo = s.scalar(select(func.min(Metric.step)).where(*cond))
    if lo is None:
        return MetricSeries(name=name, count=0, downsampled=False, **EMPTY)
    hi = s.scalar(select(func.max(Metric.step)).where(*cond))
    span = hi - lo + 1
    widths = [w for w in ROLLUP_WIDTHS if w * max_points <= span]
    if widths:
        buckets = _from_rollups(s, job_id, name, lo, hi, widths[-1], max_points)
        n = sum(b[0] for b in buckets.values())
    else:
        n = s.scalar(select(func.count()).where(*cond))
        buckets = None
    if n <= max_points:
        rows = s.execute(
            select(Metric.step, Metric.wall_time, Metric.value).where(*cond).order_by(Metric.step)
        ).all()
        values = [r[2] for r in rows]
        return MetricSeries(
            name=name,
            count=n,
            downsampled=False,
            step=[float(r[0]) for r in rows],
            wall_time=[r[1] for r in rows],
            value=values,
            min=values,
            max=values,
            n=[1] * len(rows),
        )
    if buckets is None:
        g = _grid(lo, hi, 1, max_points)
        buckets = _raw_buckets(s, job_id, name, lo, hi, g)
    keys = sorted(buckets)
    b = [buckets[k] for k in keys]
    return MetricSeries(
        name=name,
        count=n,
        downsampled=True,
        step=[x[1] / x[0] for x in b],
        wall_time=[x[2] / x[0] for x in b],
        value=[x[3] / x[0] for x in b],
        min=[x[4] for x in b],
        max=[x[5] for x in b],
        n=[x[0] for x in b],
    )


Bucket = list  # [count, sum_step, sum_wall, sum_value, min, max]


def _merge(into: dict[int, Bucket], rows) -> None:
    for key, count, s_step, s_wall, s_value, mn, mx in rows:
        b = into.get(key)
        if b is None:
            into[key] = [int(count), float(s_step), float(s_wall), float(s_value), mn, mx]
        else:
            b[0] += int(count)
            b[1] += float(s_step)
            b[2] += float(s_wall)
            b[3] += float(s_value)
            b[4], b[5] = min(b[4], mn), max(b[5], mx)


def _raw_buckets(s: Session, job_id: int, name: str, a: int, b: int, g: int) -> dict[int, Bucket]:
    """Grid buckets of width g over the raw rows with a <= step <= b."""
    out: dict[int, Bucket] = {}
    if a > b:
        return out
    key = floordiv("step", str(g))
    rows = s.execute(
        text(
            f"SELECT {key}, count(*), sum(step), sum(wall_time), sum(value), min(value),"
            " max(value) FROM metrics WHERE job_id = :j AND name = :n AND step >= :a"
            f" AND step <= :b GROUP BY {key}"
        ),
        {"j": job_id, "n": name, "a": a, "b": b},
    ).all()
    _merge(out, rows)
    return out


def _from_rollups(
    s: Session, job_id: int, name: str, lo: int, hi: int, w: int, max_points: int
) -> dict[int, Bucket]:
    g = _grid(lo, hi, w, max_points)
    k = g // w
    first = -(-lo // w)  # the whole rollup buckets inside [lo, hi]
    last = (hi + 1) // w - 1
    out: dict[int, Bucket] = {}
    if first > last:
        return _raw_buckets(s, job_id, name, lo, hi, g)
    key = floordiv("bucket", str(k))
    rows = s.execute(
        text(
            f"SELECT {key}, sum(count), sum(sum_step), sum(sum_wall), sum(sum_value),"
            " min(min_value), max(max_value) FROM metric_rollups WHERE job_id = :j"
            " AND name = :n AND width = :w AND bucket >= :first AND bucket <= :last"
            f" GROUP BY {key}"
        ),
        {"j": job_id, "n": name, "w": w, "first": first, "last": last},
    ).all()
    _merge(out, rows)
    for edge in (
        _raw_buckets(s, job_id, name, lo, first * w - 1, g),
        _raw_buckets(s, job_id, name, (last + 1) * w, hi, g),
    ):
        _merge(out, [(key_, *b) for key_, b in edge.items()])
    return out
