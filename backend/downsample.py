"""Metric series read at a bounded number of points, aggregated in the database.

A range of n > max_points rows is cut into max_points equal step buckets,
    bucket(step) = floor((step - lo) * max_points / (hi - lo + 1))  in [0, max_points),
and each bucket returns its mean step, mean wall time, mean value, min and max, so a chart
keeps the curve's level and its extremes (the min/max band) from one GROUP BY.
"""

from sqlalchemy import BigInteger, func, literal, select
from sqlalchemy.orm import Session

from backend.models import Metric
from backend.schemas import MetricSeries


def read_series(
    s: Session, job_id: int, name: str, start: int | None, end: int | None, max_points: int
) -> MetricSeries:
    cond = [Metric.job_id == job_id, Metric.name == name]
    if start is not None:
        cond.append(Metric.step >= start)
    if end is not None:
        cond.append(Metric.step <= end)
    lo, hi, n = s.execute(
        select(func.min(Metric.step), func.max(Metric.step), func.count()).where(*cond)
    ).one()
    if not n:
        return MetricSeries(
            name=name, count=0, downsampled=False, step=[], wall_time=[], value=[], min=[], max=[]
        )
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
        )
    width = literal(hi - lo + 1, BigInteger)
    bucket = ((Metric.step - literal(lo, BigInteger)) * literal(max_points, BigInteger)) // width
    rows = s.execute(
        select(
            func.avg(Metric.step),
            func.avg(Metric.wall_time),
            func.avg(Metric.value),
            func.min(Metric.value),
            func.max(Metric.value),
        )
        .where(*cond)
        .group_by(bucket)
        .order_by(bucket)
    ).all()
    return MetricSeries(
        name=name,
        count=n,
        downsampled=True,
        step=[float(r[0]) for r in rows],
        wall_time=[float(r[1]) for r in rows],
        value=[float(r[2]) for r in rows],
        min=[float(r[3]) for r in rows],
        max=[float(r[4]) for r in rows],
    )
