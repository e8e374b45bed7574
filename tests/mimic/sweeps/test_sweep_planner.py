"""The planner: points inside the space and the same for the same sampler seed (on a replay
too), seeds as consecutive trials of a point, the grid walked whole, pruning by Optuna's
median and successive-halving pruners, objectives, best trial and importances."""

import itertools
import math

import pytest

from mimic.sweeps.planner import (
    TrialRecord,
    best_trial,
    importances,
    next_trial,
    objective_value,
    prune_decisions,
)
from mimic.sweeps.spec import SweepSpec

SPACE = {
    "lr": {"low": 1e-4, "high": 1e-1, "log": True},
    "rows": {"low": 64, "high": 512, "integer": True},
    "batch": {"choice": [8, 16, 32]},
}


def spec(sampler="random", seed=0, trials=40, seeds=1, pruner=None, space=SPACE, **over):
    return SweepSpec.model_validate({
        "base": {"kind": "synthetic", "config": {}},
        "space": space,
        "seeds": seeds,
        "objective": {"metric": "loss", **over.pop("objective", {})},
        "budget": {"trials": trials, "concurrency": 4},
        "sampler": {"type": sampler, "seed": seed, "startup_trials": 5},
        "pruner": pruner or {"type": "none"},
    })  # fmt: skip


def plan(s: SweepSpec, score=None) -> list[TrialRecord]:
    """Every trial of the sweep, each finished at once with score(params) when given."""
    trials = []
    while (t := next_trial(s, trials)) is not None:
        if score is not None:
            t.state, t.value = "complete", score(t.params)
        trials.append(t)
    return trials


def inside(params) -> bool:
    return (
        1e-4 <= params["lr"] <= 1e-1
        and isinstance(params["rows"], int) and 64 <= params["rows"] <= 512
        and params["batch"] in (8, 16, 32)
    )  # fmt: skip


@pytest.mark.parametrize("sampler", ["random", "tpe"])
def test_points_lie_in_the_space_and_repeat_for_the_same_seed(sampler):
    def score(p):
        return (math.log10(p["lr"]) + 2.5) ** 2 + p["batch"] / 100

    a, b = plan(spec(sampler, seed=7), score), plan(spec(sampler, seed=7), score)
    assert len(a) == 40 and all(inside(t.params) for t in a)
    assert [t.params for t in a] == [t.params for t in b]
    other = plan(spec(sampler, seed=8), score)
    assert [t.params for t in other] != [t.params for t in a]
    assert len({t.params["lr"] for t in a}) == 40  # continuous: no repeats


def test_a_replayed_sweep_draws_the_next_point_it_would_have_drawn():
    s = spec("tpe", seed=3)
    full = plan(s, lambda p: p["lr"])
    # a driver restarted after trial 24 sees only the records of 0..24
    again = next_trial(s, [TrialRecord(**vars(t)) for t in full[:25]])
    assert again.params == full[25].params and again.number == 25


def test_tpe_after_its_random_start_samples_near_the_best():
    s = spec("tpe", seed=1, trials=60, space={"lr": {"low": 1e-4, "high": 1.0, "log": True}})
    trials = plan(s, lambda p: (math.log10(p["lr"]) + 2) ** 2)  # best at lr = 0.01
    late = [abs(math.log10(t.params["lr"]) + 2) for t in trials[30:]]
    early = [abs(math.log10(t.params["lr"]) + 2) for t in trials[:5]]
    assert sorted(late)[len(late) // 2] < 0.5 < max(early)


def test_seeds_are_consecutive_trials_of_one_point():
    trials = plan(spec(seeds=[11, 22, 33], trials=9))
    assert [t.seed for t in trials] == [11, 22, 33] * 3
    for i in range(0, 9, 3):
        assert trials[i].params == trials[i + 1].params == trials[i + 2].params
    assert trials[0].params != trials[3].params


def test_the_grid_is_walked_whole_once_then_stops():
    space = {"lr": {"low": 1e-3, "high": 1e-1, "log": True, "num": 3}, "batch": [8, 16]}
    trials = plan(spec("grid", trials=None, seeds=2, space=space))
    assert len(trials) == 12
    points = [(t.params["lr"], t.params["batch"]) for t in trials[::2]]
    assert sorted(points) == sorted(itertools.product([0.001, 0.01, 0.1], [8, 16]))


def finished(number: int, curve: dict[int, float], params=None) -> TrialRecord:
    return TrialRecord(number, params or {"lr": 0.01, "rows": 64, "batch": 8}, 0, "complete",
                       value=curve[max(curve)], intermediate=curve)  # fmt: skip


def test_the_median_pruner_stops_a_trial_worse_than_the_median_at_its_step():
    s = spec(pruner={"type": "median", "startup_trials": 3})
    done = [finished(i, {10: 1.0 + i, 20: 0.5 + i}) for i in range(4)]  # medians 2.5, 2.0
    bad = TrialRecord(4, done[0].params, 0, intermediate={10: 9.0})
    good = TrialRecord(5, done[0].params, 0, intermediate={10: 1.5})
    decisions = prune_decisions(s, [*done, bad, good], [4, 5])
    assert decisions[4][0] is True and decisions[5][0] is False
    # fewer finished trials than startup_trials: nothing is pruned yet
    assert prune_decisions(s, [*done[:2], bad], [4])[4][0] is False


def test_maximising_prunes_the_low_ones():
    s = spec(pruner={"type": "median", "startup_trials": 1}, objective={"direction": "max"})
    done = [finished(i, {10: 5.0}) for i in range(3)]
    low = TrialRecord(3, done[0].params, 0, intermediate={10: 1.0})
    high = TrialRecord(4, done[0].params, 0, intermediate={10: 7.0})
    decisions = prune_decisions(s, [*done, low, high], [3, 4])
    assert decisions[3][0] is True and decisions[4][0] is False


def test_successive_halving_keeps_its_rung_notes_across_decisions():
    s = spec(pruner={"type": "successive_halving", "min_resource": 1, "reduction_factor": 2})
    trials = []
    for i, v in enumerate([1.0, 2.0, 3.0, 4.0]):  # each reaches rung 0 at step 1
        t = TrialRecord(i, {"lr": 0.01, "rows": 64, "batch": 8}, 0, intermediate={1: v})
        trials.append(t)
        prune, attrs = prune_decisions(s, trials, [i])[i]
        t.pruner_attrs = attrs  # what a driver stores with the trial
        assert attrs["completed_rung_0"] == v
        if i == 3:
            assert prune is True  # the worst of four at rung 0: outside the top half
    assert prune_decisions(s, trials, [0])[0][0] is False


def test_objective_last_and_best_and_the_best_trial():
    assert objective_value(spec(), [3.0, 1.0, 2.0]) == 2.0
    assert objective_value(spec(objective={"mode": "best"}), [3.0, 1.0, 2.0]) == 1.0
    best_max = spec(objective={"mode": "best", "direction": "max"})
    assert objective_value(best_max, [3.0, float("nan"), 2.0]) == 3.0
    assert objective_value(spec(), [float("nan")]) is None
    trials = plan(spec(trials=6), lambda p: p["lr"])
    assert best_trial(spec(), trials).value == min(t.value for t in trials)


def test_importances_name_the_field_that_moves_the_objective():
    trials = plan(spec(trials=40), lambda p: math.log10(p["lr"]) + 0.001 * p["batch"])
    found = importances(spec(), trials)
    assert set(found) == {"lr", "rows", "batch"}
    assert found["lr"] == max(found.values()) and found["lr"] > 0.5
    assert importances(spec(), trials[:1]) == {}


def test_drawing_many_at_once_equals_drawing_each_from_the_records():
    from mimic.sweeps.planner import Planner

    s = spec("tpe", seed=5, seeds=2, trials=40)
    done = plan(s, lambda p: p["lr"])[:20]
    planner = Planner(s, [TrialRecord(**vars(t)) for t in done])
    batch = [planner.next() for _ in range(8)]  # one study, grown trial by trial
    records = [TrialRecord(**vars(t)) for t in done]
    for _ in range(8):  # a fresh study from the records for each trial
        records.append(next_trial(s, records))
    assert [t.params for t in batch] == [t.params for t in records[20:]]
    assert [t.seed for t in batch] == [0, 1] * 4
