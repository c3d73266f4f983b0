"""The map-health verdict reaches the user: rs_run prints and writes it, `rangeslam run --strict`
exits 4 when it is not ok."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from rangeslam.native import binary, shared_data


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    d = tmp_path_factory.mktemp("health")
    subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", "procedural:apartment:3",
                    "--sensor", "lidar", "--out", str(d), "--seed", "5", "--duration", "60", "--quiet"],
                   check=True)
    return d / "log.carmen"


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "rangeslam.cli", "run", *args], capture_output=True, text=True,
                          check=False)


def test_a_good_map_is_ok_in_text_and_json_and_passes_strict(log, tmp_path):
    js = tmp_path / "r.json"
    p = subprocess.run([str(binary("rs_run")), "--log", str(log), "--json", str(js)], capture_output=True,
                       text=True, check=False)
    assert p.returncode == 0, p.stderr
    assert "health         ok" in p.stdout
    figures = json.loads(js.read_text())
    assert figures["health"] == "ok"
    assert figures["loop_closures"] == len(figures["loop_closure_log"]) > 0
    assert all(len(lc) == 7 and lc[5] >= 0.0 for lc in figures["loop_closure_log"])
    s = _run("--log", str(log), "--map-out", str(tmp_path / "m.pgm"), "--strict")
    assert s.returncode == 0, s.stdout + s.stderr


def test_strict_fails_a_run_whose_local_matching_is_lost(tmp_path):
    seattle = shared_data() / "radish" / "seattle-noisy.log.gz"
    if not seattle.exists():
        pytest.skip("no shared Radish logs")
    # The logs' profile with the local search on the submap for every scan (no sparse-step rule
    # either): scans are lost at the heading jumps (ATE 14 m); the graph disputes the closures it finds.
    args = ["--log", str(seattle), "--profile", "radish-sick-lms", "--map-out", str(tmp_path / "m.pgm"),
            "--set", "real_time_correlative_scan_matcher.recent_scans=0",
            "--set", "real_time_correlative_scan_matcher.sparse_recent_scans=0"]
    p = _run(*args)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "health         ok" not in p.stdout
    s = _run(*args, "--strict")
    assert s.returncode == 4
    assert "map health is" in s.stdout
