"""The sweep file: its fields and every point of its space checked against the job kind's
own schema, errors located at `space.<field>`, `seeds` or `base.config...`."""

import pytest
from pydantic import ValidationError

from mimic.jobs.synthetic import SyntheticConfig
from mimic.learn.config import TrainConfig
from mimic.sweeps.space import Range, set_path
from mimic.sweeps.spec import SweepSpec, check_points

BASE = {"kind": "synthetic", "config": {"steps": 20}}


def spec(**over) -> SweepSpec:
    doc = {
        "base": BASE,
        "space": {"lr": {"low": 1e-3, "high": 0.1, "log": True}, "batch": [8, 16]},
        "seeds": 3,
        "objective": {"metric": "loss"},
        "budget": {"trials": 12, "concurrency": 2},
        **over,
    }
    return SweepSpec.model_validate(doc)


def located(exc: pytest.ExceptionInfo) -> list[tuple]:
    return [tuple(e["loc"]) for e in exc.value.errors()]


def test_a_valid_file_parses_its_dimensions_and_seed_count():
    s = spec()
    assert isinstance(s.space["lr"], Range) and s.space["lr"].log
    assert s.space["batch"].choice == [8, 16]
    assert s.seeds == [0, 1, 2] and s.trials == 12
    check_points(s, SyntheticConfig, BASE["config"])  # no error


def test_a_range_leaving_the_schema_is_named_at_its_field():
    s = spec(space={"lr": {"low": 0.01, "high": 5.0}})  # SyntheticConfig.lr <= 1
    with pytest.raises(ValidationError) as e:
        check_points(s, SyntheticConfig, BASE["config"])
    assert located(e) == [("space", "lr")]
    assert "5.0" in e.value.errors()[0]["msg"] and "less than or equal to 1" in str(e.value)


def test_a_choice_value_of_the_wrong_type_and_a_bad_seed_are_named():
    with pytest.raises(ValidationError) as e:
        check_points(spec(space={"batch": [8, "many"]}), SyntheticConfig, {})
    assert located(e) == [("space", "batch")]
    with pytest.raises(ValidationError) as e:
        check_points(spec(seeds=[0, -1]), SyntheticConfig, {})
    assert located(e) == [("seeds",)]


def test_fields_checked_together_are_caught_at_the_corners_of_the_space():
    # rows × dim is bounded jointly: each end alone passes, the two largest together do not
    s = spec(space={"rows": {"low": 8, "high": 8192, "integer": True},
                    "dim": {"low": 1, "high": 4096, "integer": True}})  # fmt: skip
    with pytest.raises(ValidationError) as e:
        check_points(s, SyntheticConfig, {})
    assert located(e)[0][0] == "space" and "rows × dim" in str(e.value)


def test_nested_fields_by_dotted_path_against_the_train_schema():
    base = {"env": {"id": "InvertedPendulum-v5"}, "algo": {"name": "ppo"}, "iterations": 2}
    s = SweepSpec.model_validate({
        "base": {"kind": "train", "config": base},
        "space": {"algo.actor_lr": {"low": 1e-5, "high": 1e-3, "log": True}},
        "objective": {"metric": "eval/return.mean", "direction": "max"},
        "budget": {"trials": 3},
    })  # fmt: skip
    check_points(s, TrainConfig, base)
    s = s.model_copy(update={"space": {"algo.actor_lr": Range(low=-1, high=1e-3)}})
    with pytest.raises(ValidationError) as e:
        check_points(s, TrainConfig, base)
    assert located(e) == [("space", "algo.actor_lr")]


@pytest.mark.parametrize(
    ("over", "loc", "words"),
    [
        ({"space": {"lr": {"low": 1, "high": 0.1}}}, ("space", "lr"), "below low"),
        ({"space": {"lr": {"low": 0, "high": 1, "log": True}}}, ("space", "lr"), "low > 0"),
        ({"space": {"lr": "fast"}}, ("space", "lr"), "expected a list"),
        ({"space": {"bad path!": [1]}}, ("space", "bad path!"), "dotted config path"),
        ({"space": {"seed": [1, 2]}}, ("space", "seed"), "use `seeds`"),
        ({"seeds": [1, 1]}, ("seeds",), "repeat"),
        ({"budget": {"concurrency": 2}}, ("budget", "trials"), "required"),
        ({"sampler": {"type": "grid"}}, ("space", "lr"), "needs `num`"),
        ({"pruner": {"type": "hyperband"}}, ("pruner", "type"), "median"),
    ],
)
def test_bad_files_are_refused_at_the_field(over, loc, words):
    with pytest.raises(ValidationError) as e:
        spec(**over)
    assert loc in located(e), e.value
    assert words in str(e.value)


def test_a_grid_counts_its_points_and_seeds():
    s = spec(
        sampler={"type": "grid"},
        budget={"concurrency": 2},
        space={"lr": {"low": 1e-3, "high": 1e-1, "log": True, "num": 3}, "batch": [8, 16]},
    )
    assert s.space["lr"].grid() == [0.001, 0.01, 0.1]
    assert s.grid_size() == 6 and s.trials == 18  # 6 points × 3 seeds


def test_set_path_makes_missing_sections_and_refuses_a_scalar_in_the_way():
    assert set_path({"a": {"b": 1}}, "a.c.d", 2) == {"a": {"b": 1, "c": {"d": 2}}}
    with pytest.raises(ValidationError) as e:
        set_path({"a": 3}, "a.b", 1)
    assert located(e) == [("space", "a.b")]


def test_a_bad_base_config_is_named_under_base():
    with pytest.raises(ValidationError) as e:
        check_points(spec(), SyntheticConfig, {"steps": 0})
    assert located(e) == [("base", "config", "steps")]
