"""What a sweep does next, as a pure function of its trials so far: the point of trial N, and
whether a running trial is pruned. Optuna supplies the samplers (random, TPE) and pruners
(median, successive halving) and the parameter importances.

The trials are the record (a service keeps them in its database, a local run in memory);
Optuna's study is rebuilt from them for each decision, so a restarted driver decides as the
one before it would have, and no Optuna state must be stored beside them. (Optuna's own RDB
storage cannot share the service's database: it keeps its schema version in the same
`alembic_version` table as the service's migrations.) The point of trial N is drawn with a
sampler seeded by (sampler seed, point index), so it is the same on every replay.

Trial N runs point N // S with seed N % S (S seeds): the seeds of a point are consecutive
trials with the same parameters, and each is its own Optuna trial (an observation of that
point under another seed).
"""

import logging
import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import optuna
from optuna.distributions import (
    BaseDistribution,
    CategoricalDistribution,
    FloatDistribution,
    IntDistribution,
)
from optuna.trial import TrialState, create_trial

from mimic.sweeps.space import Choice, grid_values
from mimic.sweeps.spec import SweepSpec

optuna.logging.set_verbosity(logging.WARNING)

TrialStateName = Literal["running", "complete", "pruned", "failed"]
_OPTUNA_STATE = {
    "running": TrialState.RUNNING,
    "complete": TrialState.COMPLETE,
    "pruned": TrialState.PRUNED,
    "failed": TrialState.FAIL,
}


@dataclass
class TrialRecord:
    number: int
    params: dict[str, Any]  # dotted config path -> value
    seed: int
    state: TrialStateName = "running"
    value: float | None = None  # the objective (complete trials)
    intermediate: dict[int, float] = field(default_factory=dict)  # step -> value
    pruner_attrs: dict[str, Any] = field(default_factory=dict)  # the pruner's own notes


def distributions(spec: SweepSpec) -> dict[str, BaseDistribution]:
    """Optuna's view of the space; a choice is sampled as the index of its value."""
    out: dict[str, BaseDistribution] = {}
    for path, dim in spec.space.items():
        if isinstance(dim, Choice):
            out[path] = CategoricalDistribution(list(range(len(dim.choice))))
        elif dim.integer:
            out[path] = IntDistribution(int(dim.low), int(dim.high), log=dim.log)
        else:
            out[path] = FloatDistribution(dim.low, dim.high, log=dim.log)
    return out


def _encode(spec: SweepSpec, params: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for path, dim in spec.space.items():
        value = params[path]
        out[path] = dim.choice.index(value) if isinstance(dim, Choice) else value
    return out


def _decode(spec: SweepSpec, raw: dict[str, Any]) -> dict[str, Any]:
    out = {}
    for path, dim in spec.space.items():
        value = raw[path]
        out[path] = dim.choice[value] if isinstance(dim, Choice) else dim.cast(value)
    return out


def _point_seed(spec: SweepSpec, point: int) -> int:
    return int(np.random.SeedSequence([spec.sampler.seed, point]).generate_state(1)[0])


def build_study(
    spec: SweepSpec, trials: list[TrialRecord], sampler=None, pruner=None
) -> optuna.Study:
    direction = "minimize" if spec.objective.direction == "min" else "maximize"
    study = optuna.create_study(direction=direction, sampler=sampler, pruner=pruner)
    dists = distributions(spec)
    for t in sorted(trials, key=lambda t: t.number):
        done = t.state == "complete" and t.value is not None and math.isfinite(t.value)
        study.add_trial(
            create_trial(
                state=_OPTUNA_STATE[t.state]
                if (t.state != "complete" or done)
                else TrialState.FAIL,
                params=_encode(spec, t.params),
                distributions=dists,
                value=t.value if done else None,
                intermediate_values=dict(t.intermediate),
                system_attrs=dict(t.pruner_attrs),
                user_attrs={"number": t.number},
            )
        )
    return study


def grid_point(spec: SweepSpec, point: int) -> dict[str, Any]:
    """The grid's point number `point`, the last field varying fastest."""
    out = {}
    for path, dim in reversed(list(spec.space.items())):
        values = grid_values(dim)
        point, i = divmod(point, len(values))
        out[path] = values[i]
    return {p: out[p] for p in spec.space}


class Planner:
    """Draws trial number len(trials), then the next, and so on. TPE's study is built from the
    records once and then grown by each trial drawn, exactly as a rebuild from the records
    would be, so drawing many trials at once costs one build."""

    def __init__(self, spec: SweepSpec, trials: list[TrialRecord]):
        self.spec, self.trials = spec, list(trials)
        self._study: optuna.Study | None = None

    def next(self) -> TrialRecord | None:
        """The next trial (recorded as drawn), or None when the budget is spent."""
        spec, number = self.spec, len(self.trials)
        if number >= spec.trials:
            return None
        n_seeds = len(spec.seeds)
        point, seed = divmod(number, n_seeds)
        if seed:  # another seed of the point the trial before opened
            params = dict(self.trials[point * n_seeds].params)
            if self._study is not None:
                self._study.add_trial(self._frozen(params))
        elif spec.sampler.type == "grid":
            params = grid_point(spec, point)
        elif spec.sampler.type == "random":  # needs no history: no study to build
            sampler = optuna.samplers.RandomSampler(seed=_point_seed(spec, point))
            study = optuna.create_study(sampler=sampler)
            params = _decode(spec, study.ask(distributions(spec)).params)
        else:
            if self._study is None:
                self._study = build_study(spec, self.trials)
            self._study.sampler = optuna.samplers.TPESampler(
                seed=_point_seed(spec, point), n_startup_trials=spec.sampler.startup_trials
            )
            params = _decode(spec, self._study.ask(distributions(spec)).params)
        record = TrialRecord(number=number, params=params, seed=spec.seeds[seed])
        self.trials.append(record)
        return record

    def _frozen(self, params: dict[str, Any]):
        return create_trial(state=TrialState.RUNNING, params=_encode(self.spec, params),
                            distributions=distributions(self.spec))  # fmt: skip


def next_trial(spec: SweepSpec, trials: list[TrialRecord]) -> TrialRecord | None:
    """Trial number len(trials) (the trials so far are 0 .. len - 1), or None when the budget
    is spent."""
    return Planner(spec, trials).next()


def make_pruner(spec: SweepSpec) -> optuna.pruners.BasePruner | None:
    p = spec.pruner
    if p.type == "median":
        return optuna.pruners.MedianPruner(
            n_startup_trials=p.startup_trials, n_warmup_steps=p.warmup_steps
        )
    if p.type == "successive_halving":
        return optuna.pruners.SuccessiveHalvingPruner(
            min_resource=p.min_resource, reduction_factor=p.reduction_factor
        )
    return None


def prune_decisions(
    spec: SweepSpec, trials: list[TrialRecord], numbers: list[int]
) -> dict[int, tuple[bool, dict[str, Any]]]:
    """For each running trial in `numbers` (with an intermediate value): (prune it?, the
    pruner's notes to keep with it). Directions are Optuna's: a "max" objective's values are
    compared as such."""
    pruner = make_pruner(spec)
    if pruner is None or not numbers:
        return {}
    study = build_study(spec, trials, pruner=pruner)
    by_number = {t.user_attrs["number"]: t for t in study.get_trials(deepcopy=False)}
    out = {}
    for number in numbers:
        frozen = by_number[number]
        if frozen.state != TrialState.RUNNING or not frozen.intermediate_values:
            continue
        prune = bool(pruner.prune(study, frozen))
        attrs = study._storage.get_trial(frozen._trial_id).system_attrs  # the pruner's notes
        out[number] = (prune, dict(attrs))
    return out


def objective_value(spec: SweepSpec, values: list[float]) -> float | None:
    """The objective of a finished trial from its metric series (in step order)."""
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return None
    if spec.objective.mode == "last":
        return finite[-1]
    return min(finite) if spec.objective.direction == "min" else max(finite)


def importances(spec: SweepSpec, trials: list[TrialRecord]) -> dict[str, float]:
    """PED-ANOVA importance of each space field for the objective (Optuna's fANOVA needs
    scikit-learn); {} until two complete trials differ in their parameters."""
    complete = [t for t in trials if t.state == "complete" and t.value is not None]
    if len(complete) < 2 or len({repr(sorted(t.params.items())) for t in complete}) < 2:
        return {}
    study = build_study(spec, complete)
    try:
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        found = optuna.importance.get_param_importances(study, evaluator=evaluator)
    except (RuntimeError, ValueError):  # a space with one value, or too few trials
        return {}
    return {p: float(found.get(p, 0.0)) for p in spec.space}


def best_trial(spec: SweepSpec, trials: list[TrialRecord]) -> TrialRecord | None:
    complete = [t for t in trials if t.state == "complete" and t.value is not None]
    if not complete:
        return None
    sign = 1 if spec.objective.direction == "min" else -1
    return min(complete, key=lambda t: (sign * t.value, t.number))
