"""Tuning ranges read from the logs: filter.min_amplitude is searched in the logs' own units."""

from __future__ import annotations

import pytest
from rangeslam.errors import InputError
from rangeslam.tuning.space import resolve_data_bounds, space_from_mapping


def _info(p25: float | None, p50_range: float = 2.0, max_range: float = 4.9) -> dict:
    amp = {"n": 100, "p25": p25} if p25 is not None else {"n": 0}
    return {"amplitude": amp, "range_m": {"n": 100, "p01": 0.15, "p50": p50_range, "max": max_range}}


SPACE = {"name": "itof-filter", "parameters": [
    {"name": "filter.min_amplitude", "low": 0, "high": "data"},
    {"name": "max_range", "low": "data", "high": "data"},
    {"name": "constraint_builder.min_score", "low": 0.5, "high": 0.9},
]}


def test_bounds_come_from_every_log():
    space = space_from_mapping(SPACE, "itof.yaml")
    assert set(space.from_data) == {"filter.min_amplitude", "max_range"}
    infos = {"a.log": _info(0.031, 2.4, 4.95), "b.log": _info(0.027, 1.9, 4.99)}
    resolved = resolve_data_bounds(space, ["a.log", "b.log"], info_of=infos.__getitem__)
    by = {p.name: p for p in resolved.params}
    assert (by["filter.min_amplitude"].low, by["filter.min_amplitude"].high) == (0.0, 0.027)
    assert (by["max_range"].low, by["max_range"].high) == (2.4, 4.95)
    assert (by["constraint_builder.min_score"].low, by["constraint_builder.min_score"].high) == (0.5, 0.9)
    # counts from a driver: the same space searches thousands, not hundredths
    counts = resolve_data_bounds(space, ["c.log"], info_of=lambda _: _info(180.0))
    assert {p.name: p.high for p in counts.params}["filter.min_amplitude"] == 180.0


def test_a_log_without_amplitudes_cannot_give_an_amplitude_range():
    space = space_from_mapping(SPACE, "itof.yaml")
    with pytest.raises(InputError, match="holds no amplitudes"):
        resolve_data_bounds(space, ["lidar.log"], info_of=lambda _: _info(None))


def test_only_unit_dependent_keys_may_take_data_bounds():
    bad = {"parameters": [{"name": "constraint_builder.min_score", "low": "data", "high": 0.9}]}
    with pytest.raises(InputError, match="may take a bound from the data"):
        space_from_mapping(bad, "bad.yaml")
