"""Logs that write "no return" and amplitudes their own way map exactly as logs that do not.

The project's simulator can write a beam without return as 0, as maximum_range or as
maximum_range + 1 (what many drivers do), and amplitudes scaled to real numbers. What the file
declares is honoured, so every convention gives the same filtered points and so the same map, bit
for bit; a log-info run reports what each file declares.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from rangeslam.benchmarks.foreign import find_cases, score
from rangeslam.cli import main
from rangeslam.native import shared_data
from rangeslam.slam_runner import run_slam


def _simulate(out: Path, sensor: str, *extra: str) -> Path:
    subprocess.run([sys.executable, "-m", "rangeslam.cli", "sim", "--world", "procedural:apartment:3",
                    "--sensor", sensor, "--out", str(out), "--seed", "4", "--duration", "40", "--quiet",
                    *extra], check=True)
    return out / "log.carmen"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    d = tmp_path_factory.mktemp("conventions")
    return {
        "zero": _simulate(d / "zero", "lidar"),
        "max": _simulate(d / "max", "lidar", "--no-return", "max"),
        "max+1": _simulate(d / "max1", "lidar", "--no-return", "max+1"),
        "itof": _simulate(d / "itof", "itof"),
        "itof-real": _simulate(d / "itof_real", "itof", "--no-return", "max+1", "--amplitude-scale", "0.001"),
    }


def _map_bytes(log: Path, out: Path, params: dict[str, float] | None = None) -> tuple[bytes, dict]:
    run = run_slam(log, map_out=out, params=params or {})
    return out.read_bytes(), run.figures


def test_no_return_codes_give_the_same_map(logs, tmp_path):
    base, f0 = _map_bytes(logs["zero"], tmp_path / "zero.pgm")
    assert f0["refused"] == 0 and f0["beams_no_return"] == 0 and f0["beams_invalid"] > 0
    for code in ("max", "max+1"):
        m, f = _map_bytes(logs[code], tmp_path / f"{code}.pgm")
        assert f["refused"] == 0
        assert f["beams_no_return"] == f0["beams_invalid"]  # the same beams, now declared as no return
        assert m == base, f"no return written as {code} changed the map"


def test_amplitude_threshold_in_the_log_units(logs, tmp_path):
    # counts 0..~60000 in one log, the same amplitudes x 0.001 in the other: thresholds 20 and 0.02
    a, fa = _map_bytes(logs["itof"], tmp_path / "a.pgm", {"filter.min_amplitude": 20.0})
    b, fb = _map_bytes(logs["itof-real"], tmp_path / "b.pgm", {"filter.min_amplitude": 0.02})
    assert fa["refused"] == 0 and fb["refused"] == 0
    assert fa["beams_low_amplitude"] == fb["beams_low_amplitude"] > 0
    assert a == b


def test_log_info_reports_what_the_file_declares(logs, tmp_path, capsys):
    out = tmp_path / "info.json"
    assert main(["log-info", str(logs["itof-real"]), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    info = json.loads(out.read_text())
    assert "max range      declared" in text and "amplitude" in text
    assert info["max_range_sources"]["message"] == info["scans"]
    assert info["no_return"] > 0 and info["invalid"] == 0
    amp = info["amplitude"]
    assert 0.0 < amp["p50"] < 70.0  # the log's real-valued units, not raw counts
    assert amp["p50"] != round(amp["p50"])


def test_sim_other_lidar_maps_reach_their_floor(tmp_path):
    """The second simulator's LiDAR logs: Chamfer within 2 cm of the floor its README gives."""
    folder = shared_data() / "sim-other"
    cases = [c for c in find_cases(folder) if c.name.endswith("_lidar")] if folder.is_dir() else []
    if not cases:
        pytest.skip(f"skipped: no sim-other LiDAR logs in {folder}")
    floors = {"small_house_lidar": 0.030, "hospital_section_lidar": 0.028}
    for case in cases:
        r = score(case, tmp_path / case.name)
        assert r["refused"] == 0
        assert r["chamfer_mean_m"] <= floors.get(case.name, 0.03) + 0.02, r


def test_the_shipped_itof_profile_maps_either_unit(logs, tmp_path):
    """The shipped iToF profile holds no threshold in one camera's units: it maps a log in raw
    counts and the same log in real-valued remissions alike."""
    from rangeslam.profiles.text import load_parameters

    prof = load_parameters("itof-80deg")
    a, fa = _map_bytes(logs["itof"], tmp_path / "counts.pgm", prof)
    b, fb = _map_bytes(logs["itof-real"], tmp_path / "real.pgm", prof)
    assert fa["refused"] == fb["refused"] == 0
    assert fa["beams_low_amplitude"] == fb["beams_low_amplitude"] == 0
    assert a == b
