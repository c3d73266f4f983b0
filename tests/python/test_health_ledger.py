"""The health ledger (rangeslam.benchmarks.ledger): what the benchmarks append, and the confusion table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from rangeslam.benchmarks import ledger, radish_loo


def test_record_needs_a_ledger_an_ate_and_a_verdict(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    monkeypatch.delenv(ledger.ENV, raising=False)
    assert ledger.record("b", "c", "graph", "defaults", 0.05, {"health": "ok", "health_flags": 0}) is None
    path = tmp_path / "l.jsonl"
    monkeypatch.setenv(ledger.ENV, str(path))
    assert ledger.record("b", "c", "graph", "defaults", None, {"health": "ok"}) is None
    assert ledger.record("b", "c", "graph", "defaults", 0.05, {"scans": 3}) is None
    assert not path.exists()
    e = ledger.record("bench-x", "intel", "hector", "hector.map_size=4096", 1.8,
                      {"health": "broken", "health_flags": 1})
    assert e is not None and e.health == "broken"
    line = json.loads(path.read_text().splitlines()[0])
    assert line["benchmark"] == "bench-x" and line["ate_m"] == 1.8 and line["health_flag_names"] == ["low-score"]
    with pytest.raises(ValueError):
        ledger.record("b", "c", "graph", "defaults", 0.05, health="fine")


def test_confusion_table_and_violations(tmp_path: Path):
    path = tmp_path / "l.jsonl"
    runs = [(0.05, "ok", 0), (0.10, "ok", 0), (0.08, "suspect", 2), (0.3, "ok", 0), (0.3, "broken", 8),
            (0.51, "ok", 0), (2.0, "broken", 1), (math.nan, "ok", 0)]
    for i, (ate, h, f) in enumerate(runs):
        ledger.record("bench-t", f"case{i}", "graph", "defaults", ate, health=h, health_flags=f, path=path)
    c = ledger.confusion(ledger.read(path))
    assert c["runs"] == 8
    assert c["table"]["<= 0.10 m"] == {"ok": 2, "suspect": 1, "broken": 0}
    assert c["table"]["0.10-0.50 m"] == {"ok": 1, "suspect": 0, "broken": 1}
    assert c["table"]["> 0.50 m"] == {"ok": 1, "suspect": 0, "broken": 1}
    assert sorted(v["case"] for v in c["violations"]) == ["case2", "case5"]
    assert [e["case"] for e in c["no_finite_ate"]] == ["case7"]
    text = ledger.format_table(c)
    assert "2 run(s) break it" in text and "case5" in text
    out = tmp_path / "t.json"
    assert ledger.main(["--ledger", str(path), "--json", str(out)]) == 0
    assert ledger.main(["--ledger", str(path), "--strict"]) == 1
    assert json.loads(out.read_text())["table"] == c["table"]


def test_params_tag_is_stable():
    assert ledger.params_tag({}) == "defaults"
    assert ledger.params_tag({"b": 2.0, "a": 0.5}, "radish-sick-lms") == "radish-sick-lms a=0.5 b=2"


def test_radish_loo_runs_again_what_was_cached_without_a_verdict():
    assert not radish_loo._complete(0.07)  # an older cache held the ATE alone
    assert not radish_loo._complete({"ate_m": 0.07})
    assert radish_loo._complete({"ate_m": 0.07, "health": "ok", "health_flags": 0})
