"""Search spaces, the schema mirror, data files and aggregation: validation before any run."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rangeslam.errors import InputError
from rangeslam.tuning.data import Dataset, DataSpec, data_from_mapping, load_data
from rangeslam.tuning.runners import TrialResult, aggregate
from rangeslam.tuning.schema import load_keys
from rangeslam.tuning.space import Param, SearchSpace, load_space, space_from_mapping

ROOT = Path(__file__).resolve().parents[2]


def test_tuner_schema_is_the_profiles_mirror():
    # the mirror itself is checked against the C table by test_profiles_schema.py
    from rangeslam.profiles import schema

    keys = load_keys()
    assert [k.name for k in keys.values()] == [k.name for k in schema.KEYS]
    assert keys["constraint_builder.min_score"].high == pytest.approx(0.99)
    assert keys["optimize_every_n_nodes"].type == "int"
    assert keys["motion_filter.max_angle_radians"].default == pytest.approx(math.pi / 180)
    assert keys["capacity.max_stored_points"].default == 2 ** 20


def test_shipped_spaces_load():
    p5 = load_space("paper5")
    assert p5.names == ["constraint_builder.min_score", "optimize_every_n_nodes", "max_range", "min_range",
                        "submaps.num_range_data"]
    assert p5.int_mask.tolist() == [False, True, False, False, True]
    assert p5.params[1].log and not p5.params[4].log
    big = load_space("graph12")
    assert big.dim == 12 and big.fixed == {"algorithm": 0}


def _space(**override) -> dict:
    entry = {"name": "max_range", "low": 1.0, "high": 15.0, "type": "real"}
    entry.update(override)
    return {"parameters": [entry]}


@pytest.mark.parametrize("override, message", [
    ({"name": "max_rnge"}, "unknown parameter 'max_rnge'"),
    ({"low": 5.0, "high": 5.0}, "empty range"),
    ({"low": 9.0, "high": 2.0}, "inverted range"),
    ({"name": "min_range", "low": 0.0, "high": 0.1, "log": True}, "log scale needs low > 0"),
    ({"low": 0.01, "high": 15.0}, "leaves the schema's bounds [0.05, 200]"),
    ({"name": "optimize_every_n_nodes", "low": 50, "high": 2000, "type": "real"}, "use type: int"),
    ({"name": "optimize_every_n_nodes", "low": 50.5, "high": 2000, "type": "int"}, "integer bounds"),
    ({"type": "float"}, "type must be 'int' or 'real'"),
    ({"log": "yes"}, "'log' must be true or false"),
    ({"step": 2}, "unknown field(s) step"),
    ({"high": None}, "high must be a finite number"),
])
def test_bad_space_is_refused_with_a_clear_message(override, message):
    with pytest.raises(InputError) as err:
        space_from_mapping(_space(**override), "s.yaml")
    assert message in str(err.value)


def test_bad_space_files_are_refused(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_space(tmp_path / "nope.yaml")
    (tmp_path / "bad.yaml").write_text("parameters: [ {name: max_range")
    with pytest.raises(InputError, match="not valid YAML"):
        load_space(tmp_path / "bad.yaml")
    (tmp_path / "dup.yaml").write_text(yaml.safe_dump({"parameters": [_space()["parameters"][0]] * 2}))
    with pytest.raises(InputError, match="listed twice"):
        load_space(tmp_path / "dup.yaml")
    with pytest.raises(InputError, match="non-empty 'parameters'"):
        space_from_mapping({"parameters": []})
    with pytest.raises(InputError, match="both tuned and fixed"):
        space_from_mapping({**_space(), "fixed": {"max_range": 3.0}})
    with pytest.raises(InputError, match="fixed: algorithm = 7"):
        space_from_mapping({**_space(), "fixed": {"algorithm": 7}})


def test_unit_cube_transforms_round_trip_and_integers_own_equal_cells():
    s = SearchSpace([Param("r", 1.0, 15.0), Param("n", 50, 2000, "int", log=True), Param("k", 2, 5, "int")])
    vals = {"r": 4.2, "n": 317, "k": 3}
    assert s.to_params(s.to_unit(vals)) == vals
    assert type(s.to_params(s.to_unit(vals))["n"]) is int
    # four integers in [2, 5] each own a quarter of the cube
    ks = [s.params[2].from_unit(u) for u in np.linspace(0.001, 0.999, 400)]
    assert [ks.count(v) for v in (2, 3, 4, 5)] == [100, 100, 100, 100]
    # the log scale puts the geometric mean of the range in the middle
    assert s.params[1].from_unit(0.5) == round(math.sqrt(49.5 * 2000.5))
    nb = s.rounded_neighbours(np.array([0.3, 0.5, 0.4]))
    assert len(nb) == 4 and {s.to_params(r)["k"] for r in nb} == {3, 4}
    assert {s.to_params(r)["n"] for r in nb} == {314, 315}


def _data_doc(**kw) -> dict:
    doc = {"datasets": [{"name": "a", "log": "a.log", "gt": "a.yaml", "repeats": 2}]}
    doc.update(kw)
    return doc


def test_data_file_needs_its_files(tmp_path):
    with pytest.raises(InputError, match="missing data file"):
        data_from_mapping(_data_doc(), tmp_path)
    (tmp_path / "a.log").write_text("x")
    (tmp_path / "a.yaml").write_text("x")
    spec = data_from_mapping(_data_doc(sensor="tof1"), tmp_path)
    assert spec.datasets[0].seeds == (1, 2) and spec.sensor == "tof1"
    with pytest.raises(InputError, match="data file .* not found"):
        load_data(tmp_path / "D.yaml")


@pytest.mark.parametrize("doc, message", [
    (_data_doc(metric="ate"), "metric must be one of"),
    (_data_doc(aggregate="max"), "aggregate must be one of"),
    ({"datasets": [{"log": "a.log", "gt": "a.yaml", "repeats": 0}]}, "repeats must be a positive integer"),
    ({"datasets": [{"log": "a.log", "gt": "a.yaml", "seeds": [1, 1]}]}, "seeds repeat"),
    ({"datasets": [{"log": "a.log"}]}, "needs 'log' and 'gt'"),
    ({"datasets": []}, "non-empty 'datasets'"),
    (_data_doc(penalty_m=-1), "penalty_m must be a positive"),
    (_data_doc(color="red"), "unknown field(s) color"),
])
def test_bad_data_file_is_refused(doc, message):
    with pytest.raises(InputError) as err:
        data_from_mapping(doc, Path("."), check_files=False)
    assert message in str(err.value)


def _spec(aggregate_kind: str = "mean") -> DataSpec:
    return DataSpec([Dataset("a", Path("a"), Path("a"), 1.0, (1, 2)), Dataset("b", Path("b"), Path("b"), 3.0, (1, 2))],
                    aggregate=aggregate_kind, penalty_m=2.0)


def test_aggregate_weighted_mean_with_standard_errors():
    res = [TrialResult("a", 1, 0.10), TrialResult("a", 2, 0.20), TrialResult("b", 1, 0.30), TrialResult("b", 2, 0.30)]
    ev = aggregate(res, _spec())
    assert ev.value == pytest.approx(0.25 * 0.15 + 0.75 * 0.30)
    assert ev.sem == pytest.approx(0.25 * 0.05)  # b's repeats agree: SEM 0
    assert not ev.failed and ev.per_dataset["a"]["sem"] == pytest.approx(0.05)


def test_aggregate_records_failures_with_the_penalty_and_the_reason():
    res = [TrialResult("a", 1, 0.10), TrialResult("a", 2, None, failed=True, reason="solver diverged"),
           TrialResult("b", 1, 0.30), TrialResult("b", 2, 0.50)]
    ev = aggregate(res, _spec())
    assert ev.failed and "a/seed 2: solver diverged" in ev.reason
    assert ev.per_dataset["a"]["mean"] == pytest.approx((0.10 + 2.0) / 2)
    assert len(ev.runs) == 4
    med = aggregate(res, _spec("median"))
    assert med.value == pytest.approx(0.40) and med.sem is None  # b carries 3/4 of the weight
