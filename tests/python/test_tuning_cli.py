"""tune-profile end to end with the synthetic runner: profile, report, bad input, resume after a
kill, local and Dask workers, transfer."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from rangeslam.profiles.text import read_profile
from rangeslam.tuning.cli import main

SPACE = {"name": "t3", "parameters": [
    {"name": "constraint_builder.min_score", "low": 0.5, "high": 0.99, "type": "real"},
    {"name": "optimize_every_n_nodes", "low": 50, "high": 2000, "type": "int", "log": True},
    {"name": "max_range", "low": 1.0, "high": 15.0, "type": "real"},
]}


@pytest.fixture()
def files(tmp_path: Path) -> dict[str, Path]:
    (tmp_path / "space.yaml").write_text(yaml.safe_dump(SPACE))
    data = {"sensor": "test-lidar", "datasets": [
        {"name": "a", "log": "a.log", "gt": "a.yaml", "repeats": 2},
        {"name": "b", "log": "b.log", "gt": "b.yaml"},
        {"name": "c", "log": "c.log", "gt": "c.yaml"}]}
    (tmp_path / "D.yaml").write_text(yaml.safe_dump(data))
    (tmp_path / "AB.yaml").write_text(yaml.safe_dump({**data, "datasets": data["datasets"][:2]}))
    return {"space": tmp_path / "space.yaml", "data": tmp_path / "D.yaml", "ab": tmp_path / "AB.yaml",
            "dir": tmp_path}


def _db_rows(db: Path, kind: str = "trial") -> list[tuple]:
    con = sqlite3.connect(str(db))
    try:
        return con.execute("SELECT id, status, params, value FROM trials WHERE kind = ? ORDER BY id",
                           (kind,)).fetchall()
    finally:
        con.close()


def test_tune_writes_profile_and_report(files, capsys):
    out = files["dir"] / "P.yaml"
    rc = main(["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "12", "--out", str(out),
               "--runner", "synthetic:noise=0.002,fail_above=0.9", "--report", str(files["dir"] / "rep"),
               "--quiet", "--seed", "5"])
    assert rc == 0
    read = read_profile(out)  # the one reader takes what tune-profile writes
    prof = read.params
    assert read.sensor == "test-lidar" and read.metadata["tuning"]["space"] == "t3"
    assert type(prof["optimize_every_n_nodes"]) is int and 50 <= prof["optimize_every_n_nodes"] <= 2000
    meta = read.metadata["tuning"]
    assert meta["budget"] == 12 and meta["trials"] == 12 and meta["space"] == "t3"
    assert meta["datasets"] == ["a", "b"] and meta["error"]["observed_m"] < meta["baseline_error_m"]
    rows = _db_rows(out.with_name("P.tuning") / "trials.sqlite")
    assert len(rows) == 12 and all(r[1] in ("complete", "failed") for r in rows)
    # the profile holds the recommended trial's parameters exactly
    best = next(r for r in rows if r[0] == meta["error"]["trial"])
    assert yaml.safe_load(best[2])["max_range"] == prof["max_range"]
    for name in ("report.md", "report.html", "best_error.png", "rolling_median.png"):
        assert (files["dir"] / "rep" / name).stat().st_size > 200
    md = (files["dir"] / "rep" / "report.md").read_text()
    assert "Table I: parameters" in md and "| optimize_every_n_nodes | 50 – 2000 | log | int | " in md
    assert "Table II" in md and "| a |" in md
    assert "best trial" in capsys.readouterr().out


def test_failed_runs_are_recorded_with_penalty_and_reason(files):
    out = files["dir"] / "P.yaml"
    assert main(["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "10", "--out", str(out),
                 "--runner", "synthetic:fail_above=0.5", "--quiet", "--no-baseline"]) == 0
    con = sqlite3.connect(str(out.with_name("P.tuning") / "trials.sqlite"))
    failed = con.execute("SELECT value, reason FROM trials WHERE status = 'failed'").fetchall()
    assert failed and all(v == pytest.approx(5.0) and "solver diverged" in r for v, r in failed)
    assert con.execute("SELECT COUNT(*) FROM trials").fetchone()[0] == 10


@pytest.mark.parametrize("args, message", [
    (["--budget", "0"], "--budget must be at least 1"),
    (["--workers", "0"], "--workers must be at least 1"),
    (["--space", "nope"], "search space nope not found"),
    (["--runner", "bogus"], "unknown runner"),
    (["--runner", "synthetic:speed"], "expected key=value"),
    (["--scheduler", "localhost"], "expected an address like tcp://HOST:8786"),
])
def test_bad_arguments_exit_nonzero_with_a_message(files, capsys, args, message):
    base = {"--space": str(files["space"]), "--data": str(files["ab"]), "--budget": "5",
            "--out": str(files["dir"] / "P.yaml"), "--runner": "synthetic"}
    for k, v in zip(args[::2], args[1::2]):
        base[k] = v
    argv = [x for kv in base.items() for x in kv] + ["--quiet"]
    assert main(argv) == 1
    assert message in capsys.readouterr().err


def test_unknown_parameter_and_missing_logs_are_refused_before_any_run(files, capsys):
    bad = files["dir"] / "bad.yaml"
    bad.write_text(yaml.safe_dump({"parameters": [{"name": "submaps.num_rangedata", "low": 5, "high": 9,
                                                   "type": "int"}]}))
    out = files["dir"] / "P.yaml"
    assert main(["--space", str(bad), "--data", str(files["ab"]), "--budget", "5", "--out", str(out)]) == 1
    assert "unknown parameter 'submaps.num_rangedata'" in capsys.readouterr().err
    assert main(["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "5", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "missing data file(s)" in err and "a.log" in err
    assert not out.with_name("P.tuning").exists()


def test_existing_study_needs_resume_and_the_same_space(files, capsys):
    out = files["dir"] / "P.yaml"
    argv = ["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "8", "--out", str(out),
            "--runner", "synthetic", "--quiet"]
    assert main(argv) == 0
    assert main(argv) == 1
    assert "pass --resume" in capsys.readouterr().err
    assert main(argv[:4] + ["--budget", "10"] + argv[6:] + ["--resume"]) == 0  # extend the budget
    assert len(_db_rows(out.with_name("P.tuning") / "trials.sqlite")) == 10
    assert main(["--space", "paper5"] + argv[2:] + ["--resume"]) == 1
    assert "another space" in capsys.readouterr().err


def test_resume_after_kill_loses_and_duplicates_no_trial(files):
    out = files["dir"] / "P.yaml"
    db = out.with_name("P.tuning") / "trials.sqlite"
    argv = ["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "14", "--out", str(out),
            "--runner", "synthetic:sleep_s=0.15", "--quiet", "--no-baseline"]
    proc = subprocess.Popen([sys.executable, "-m", "rangeslam.tuning.cli", *argv],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    before: list[tuple] = []
    while time.monotonic() < deadline and proc.poll() is None:
        if db.exists():
            try:
                before = [r for r in _db_rows(db) if r[1] != "pending"]
            except sqlite3.OperationalError:
                before = []
            if len(before) >= 8:  # past the Sobol design: the GP is proposing
                break
        time.sleep(0.05)
    assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed = _db_rows(db)
    assert 8 <= len(killed) < 14
    assert main(argv + ["--resume"]) == 0
    after = _db_rows(db)
    assert [r[0] for r in after] == list(range(after[0][0], after[0][0] + 14))
    assert all(r[1] == "complete" for r in after)
    # what finished before the kill is kept as it was; what was running re-ran with the same parameters
    by_id = {r[0]: r for r in after}
    for r in killed:
        assert by_id[r[0]][2] == r[2]
        if r[1] != "pending":
            assert by_id[r[0]] == r
    assert len({r[2] for r in after}) == 14


def test_local_process_pool_runs_trials_in_other_processes(files):
    out = files["dir"] / "P.yaml"
    assert main(["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "8", "--out", str(out),
                 "--runner", "synthetic", "--workers", "2", "--quiet"]) == 0
    con = sqlite3.connect(str(out.with_name("P.tuning") / "trials.sqlite"))
    workers = {w for (w,) in con.execute("SELECT worker FROM trials")}
    assert all(not w.endswith(f":{os.getpid()}") for w in workers)
    assert con.execute("SELECT COUNT(*) FROM trials WHERE kind='trial' AND status='complete'").fetchone()[0] == 8


def test_dask_local_cluster_runs_trials_on_its_workers(files):
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed (extra 'dask')")
    out = files["dir"] / "P.yaml"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as cluster:
        with distributed.Client(cluster) as client:
            pids = set(client.run(os.getpid).values())
        rc = main(["--space", str(files["space"]), "--data", str(files["ab"]), "--budget", "8", "--out", str(out),
                   "--runner", "synthetic", "--scheduler", cluster.scheduler_address, "--quiet"])
    assert rc == 0
    con = sqlite3.connect(str(out.with_name("P.tuning") / "trials.sqlite"))
    workers = [w for (w,) in con.execute("SELECT worker FROM trials")]
    assert len(workers) == 9
    assert {int(w.rsplit(":", 1)[1]) for w in workers} <= pids
    assert yaml.safe_load(out.read_text())["tuning"]["trials"] == 8


def test_transfer_reports_dispersion_and_validation_against_default(files, capsys):
    out = files["dir"] / "T.yaml"
    rc = main(["transfer", "--space", str(files["space"]), "--data", str(files["data"]), "--train", "a,b",
               "--validate", "c", "--budget", "8", "--out", str(out), "--runner", "synthetic:shift=0.3",
               "--quiet", "--report", str(files["dir"] / "rep")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "| parameter | a | b | mean | std % | transferred |" in text
    assert "| c |" in text
    prof = yaml.safe_load(out.read_text())
    disp = prof["tuning"]["dispersion_std_pct"]
    assert set(disp) == {p["name"] for p in SPACE["parameters"]} and all(v >= 0 for v in disp.values())
    val = prof["tuning"]["validation_m"]["c"]
    assert val["transferred"] < val["default"]
    assert (files["dir"] / "rep" / "transfer.md").exists()
    assert main(["transfer", "--space", str(files["space"]), "--data", str(files["data"]), "--train", "a",
                 "--validate", "a", "--budget", "4", "--out", str(out), "--runner", "synthetic"]) == 1
