"""One profile end to end: what tune-profile writes is what the device runs.

Simulate a LiDAR log, turn it into the LD06 wire bytes the host_sim board's rangeslamd parses
(rs_emulate) and back into the CARMEN log those bytes decode to (rs_decode), tune two parameters on
that log over the board's default profile with a tiny budget, push the tuned file with
`push-profile --verify` to rangeslamd over its pty while it waits between scans, read it back with
`get-profile`, and check that every tuned parameter is, bit for bit as a float32, what the device
runs. The map rangeslamd builds after the switch equals, byte for byte, the map of a rangeslamd
booted on the stored profile over the same scans, and the map of `rangeslam run --profile` over
the same capture (rs_run reads a capture through the same LD06 driver parser). A second test
shows that these checks catch a writer that drops one parameter.
"""

from __future__ import annotations

import dataclasses
import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from _profiles_helpers import Daemon, PipeStream, start_serve, stop, tool_path, wait_for
from rangeslam.mapserver import read_pgm
from rangeslam.profiles import format as pformat
from rangeslam.profiles import link
from rangeslam.profiles import push as pushcli
from rangeslam.profiles import text as ptext
from rangeslam.profiles.link import LinkClient, StreamChannel

ROOT = Path(__file__).resolve().parents[2]
BOARD = ROOT / "boards" / "host_sim" / "board.toml"
WAIT_AT = 100  # scans mapped with the board's profile before the push
SPACE = """name: e2e
parameters:
  - {name: constraint_builder.min_score, low: 0.5, high: 0.9, type: real}
  - {name: max_range, low: 6.0, high: 11.5, type: real}
  - {name: submaps.num_range_data, low: 10, high: 40, type: int}
"""


def _cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([sys.executable, "-m", "rangeslam.cli", *args], capture_output=True, text=True,
                          timeout=timeout, check=False)
    assert proc.returncode == 0, f"rangeslam {' '.join(args)}: {proc.stdout}\n{proc.stderr}"
    return proc


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("e2e_logs")
    _cli("sim", "--world", "procedural:apartment:3", "--sensor", "lidar", "--out", str(d), "--seed", "1",
         "--duration", "20", "--quiet")
    cap = d / "log.cap"
    subprocess.run([str(tool_path("rs_emulate")), "--sensor", "ld06", "--log", str(d / "log.carmen"),
                    "--out", str(cap)], check=True, capture_output=True, timeout=60)
    subprocess.run([str(tool_path("rs_decode")), "--sensor", "ld06", "--out", str(d / "ld06.carmen"), str(cap)],
                   check=True, capture_output=True, timeout=60)
    return {"dir": d, "cap": cap, "carmen": d / "ld06.carmen", "gt": d / "gt_walls.yaml"}


def tune(logs: dict[str, Path], out_dir: Path) -> tuple[Path, dict]:
    """tune-profile in process (so a test can swap the writer); returns the profile and the
    recommended trial's parameters as the study database recorded them."""
    from rangeslam.tuning.cli import main as tune_main

    (out_dir / "space.yaml").write_text(SPACE)
    (out_dir / "data.yaml").write_text(yaml.safe_dump({
        "sensor": "sim_lidar", "base_profile": str(BOARD),
        "datasets": [{"name": "apt", "log": str(logs["carmen"]), "gt": str(logs["gt"])}]}))
    tuned = out_dir / "tuned.yaml"
    assert tune_main(["--space", str(out_dir / "space.yaml"), "--data", str(out_dir / "data.yaml"), "--budget", "3",
                      "--seed", "1", "--workers", "1", "--no-baseline", "--out", str(tuned), "--quiet"]) == 0
    trial = ptext.read_profile(tuned).metadata["tuning"]["error"]["trial"]
    con = sqlite3.connect(str(out_dir / "tuned.tuning" / "trials.sqlite"))
    try:
        (params,) = con.execute("SELECT params FROM trials WHERE id = ?", (trial,)).fetchone()
    finally:
        con.close()
    return tuned, yaml.safe_load(params)


def tail_capture(logs: dict[str, Path], tmp: Path) -> Path:
    """The LD06 capture of the simulated log without its first WAIT_AT scans: what the device parses
    after the switch (rs_decode gives the same scans from both captures; checked)."""
    lines = (logs["dir"] / "log.carmen").read_text().splitlines(keepends=True)
    out, seen = [], 0
    for ln in lines:
        if ln.startswith("#"):
            out.append(ln)
            continue
        if ln.startswith(("ROBOTLASER1", "FLASER")):
            seen += 1
            if seen <= WAIT_AT:
                continue
        elif seen < WAIT_AT:
            continue
        out.append(ln)
    (tmp / "tail.carmen").write_text("".join(out))
    cap = tmp / "tail.cap"
    subprocess.run([str(tool_path("rs_emulate")), "--sensor", "ld06", "--log", str(tmp / "tail.carmen"),
                    "--out", str(cap)], check=True, capture_output=True, timeout=60)
    subprocess.run([str(tool_path("rs_decode")), "--sensor", "ld06", "--out", str(tmp / "tail_decoded.carmen"),
                    str(cap)], check=True, capture_output=True, timeout=60)
    full = [ln for ln in logs["carmen"].read_text().splitlines() if ln.startswith("ROBOTLASER1")]
    tail = [ln for ln in (tmp / "tail_decoded.carmen").read_text().splitlines() if ln.startswith("ROBOTLASER1")]
    assert tail == full[WAIT_AT:], "the tail capture must decode to the scans after the switch"
    return cap


def check_device_runs_the_tuned_profile(tuned_params: dict, profile: Path, device: pformat.Profile) -> int:
    """Every parameter the tuner recommended is in the file with its value, and the device holds
    each parameter of the file as its float32 (u32 keys exactly). Returns how many were checked."""
    written = ptext.read_profile(profile).params
    missing = sorted(set(tuned_params) - set(written))
    assert not missing, f"tuned but not written to {profile.name}: {', '.join(missing)}"
    for k, v in tuned_params.items():
        assert written[k] == v, f"{k}: tuned {v!r}, written {written[k]!r}"
    held = device.config()
    for k, v in written.items():
        assert held[k] == pformat.check_value(k, v), f"{k}: device runs {held[k]!r}, file says {v!r}"
    return len(written)


def push_and_read_back(tmp: Path, cap: Path, tuned: Path, capsys) -> tuple[Daemon, pformat.Profile, dict]:
    state = tmp / "robot"
    state.mkdir()
    d = Daemon(state, "--sensor", f"replay://{cap}?pace=0", "--map-out", str(state / "map"),
               "--wait-profile-at", str(WAIT_AT), "--wait-timeout-ms", "60000", "--status-every", "0")
    try:
        pty = d.wait("control")["pty"]
        d.wait("waiting")
        link = f"serial://{pty}?baud=115200"
        capsys.readouterr()
        rc = pushcli.main_push(["--link", link, "--verify", "--json", str(tuned)])
        out, err = capsys.readouterr()
        assert rc == 0, err
        res = json.loads(out.strip().splitlines()[-1])
        running = tmp / "running.yaml"
        assert pushcli.main_get(["--link", link, "--out", str(running)]) == 0
        device = ptext.read_profile(running).device_profile()
    finally:
        d.finish()
    assert d.proc.returncode == 0, d.proc.stderr.read()
    return d, device, res


def run_map_of_capture(cap: Path, profile: Path, out: Path, *extra: str) -> Path:
    """`rangeslam run --profile` over an LD06 capture; returns the map."""
    _cli("run", "--log", str(cap), "--profile", str(profile), *extra, "--map-out", str(out / "map.pgm"))
    return out / "map.pgm"


def same_map(device_map: dict, run_pgm: Path) -> bool:
    """The device's map equals rs_run's bit for bit: the same cells (both pad by RS_MAP_MARGIN_CELLS)
    and the same origin."""
    dev_pgm = Path(device_map["path"])
    dev, run = read_pgm(dev_pgm)[0], read_pgm(run_pgm)[0]

    def origin(pgm: Path) -> np.ndarray:
        line = next(ln for ln in pgm.with_suffix(".yaml").read_text().splitlines() if ln.startswith("origin:"))
        return np.array(yaml.safe_load(line.split(":", 1)[1])[:2])

    return dev.shape == run.shape and np.array_equal(run, dev) and np.allclose(origin(dev_pgm), origin(run_pgm),
                                                                             atol=1e-6)


def test_tuned_profile_runs_on_the_device_and_maps_as_rangeslam_run(logs, tmp_path: Path, capsys) -> None:
    tuned, best = tune(logs, tmp_path)
    prof = ptext.read_profile(tuned)
    assert prof.sensor == "sim_lidar" and set(best) <= set(prof.params)
    d, device, res = push_and_read_back(tmp_path, logs["cap"], tuned, capsys)
    assert res["verified"] and res["parameters"] == len(prof.params) and res["sequence"] == 1
    n = check_device_runs_the_tuned_profile(best, tuned, device)
    print(f"tuned {best}; {n} parameters of {tuned.name} held by the device as written (float32)")

    (switch,) = d.of("switch")
    assert switch["active_seq"] == 1 and switch["scan"] == WAIT_AT + 1
    _, after = d.of("map")
    assert after["active_seq"] == 1 and after["max_range"] == pytest.approx(prof.params["max_range"], abs=5e-4)  # printed %.3f

    # Bit for bit: a device booted on the stored profile, fed the same scans (those after the switch),
    # builds the same map. The switch leaves nothing of the board profile's instance behind.
    tail_cap = tail_capture(logs, tmp_path)
    boot = tmp_path / "robot2"
    boot.mkdir()
    (boot / "profile_slots.bin").write_bytes((tmp_path / "robot" / "profile_slots.bin").read_bytes())
    proc = subprocess.run([str(tool_path("rangeslamd")), "--sensor", f"replay://{tail_cap}?pace=0", "--control",
                           "pty://", "--state-dir", str(boot), "--map-out", str(boot / "map"), "--status-every", "0"],
                          capture_output=True, text=True, timeout=120, check=True)
    reports = [json.loads(ln) for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert (reports[0]["running_seq"], reports[0]["source"]) == (1, 2)  # booted on the stored profile
    (booted,) = [e for e in reports if e["event"] == "map"]
    assert booted["nodes"] == after["nodes"] and booted["beams_in"] == after["beams_in"]
    assert Path(booted["path"]).read_bytes() == Path(after["path"]).read_bytes()
    def origin(m: dict) -> str:
        return next(ln for ln in Path(m["path"]).with_suffix(".yaml").read_text().splitlines()
                    if ln.startswith("origin:"))

    assert origin(booted) == origin(after)

    # The same scans through `rangeslam run --profile tuned.yaml`: rs_run reads the tail capture
    # through the LD06 driver parser, as rangeslamd does, so both map the same rs_scan_t.
    run_pgm = run_map_of_capture(tail_cap, tuned, tmp_path / "run")
    assert same_map(after, run_pgm), "rangeslam run --profile tuned.yaml maps the scans after the switch otherwise"
    print(f"map after the switch: device {after['width']}x{after['height']} cells equal, bit for bit, "
          f"to rangeslam run --profile {tuned.name} over the same capture")


def test_the_check_fails_when_the_writer_drops_a_parameter(logs, tmp_path: Path, capsys, monkeypatch) -> None:
    real_dump = ptext.dump

    def dropping_dump(profile: ptext.TextProfile, header: str | None = None) -> str:
        if "tuning" in profile.metadata:  # tune-profile's output only, not its trial files
            profile = dataclasses.replace(profile, params={k: v for k, v in profile.params.items()
                                                           if k != "max_range"})
        return real_dump(profile, header)

    monkeypatch.setattr(ptext, "dump", dropping_dump)
    tuned, best = tune(logs, tmp_path)
    assert "max_range" in best and "max_range" not in ptext.read_profile(tuned).params
    d, device, res = push_and_read_back(tmp_path, logs["cap"], tuned, capsys)
    assert res["verified"]  # the file and the device agree with each other: both lack max_range
    with pytest.raises(AssertionError, match="tuned but not written to tuned.yaml: max_range"):
        check_device_runs_the_tuned_profile(best, tuned, device)
    assert d.of("map")[-1]["max_range"] == pytest.approx(12.0)  # the board's, not the tuned value
    # and the map check fails: the device's map after the switch is not that of the tuned parameters
    _, after = d.of("map")
    tail_cap = tail_capture(logs, tmp_path)
    tuned_pgm = run_map_of_capture(tail_cap, tuned, tmp_path / "run", "--set", f"max_range={best['max_range']!r}")
    assert not same_map(after, tuned_pgm)
    # while the file as (wrongly) written, on the board's defaults, gives the device's map: the check
    # fails for the dropped parameter alone
    board = ptext.read_profile(BOARD).params
    as_written = run_map_of_capture(tail_cap, tuned, tmp_path / "run_as_written", "--set",
                                    f"max_range={board['max_range']!r}")
    assert same_map(after, as_written)


def test_verify_compares_parameters_not_only_bytes(tmp_path: Path, monkeypatch) -> None:
    """An encoder that loses a field sends bytes the device stores and returns unchanged: a byte
    comparison passes, the parameter comparison names the lost parameter."""
    real_encode = pformat.encode

    def lossy_encode(profile: pformat.Profile, seq: int | None = None, all_keys: bool = False) -> bytes:
        kept = {k: v for k, v in profile.params.items() if k != "max_range"}
        return real_encode(pformat.Profile(profile.sensor_id, kept, profile.seq), seq, all_keys)

    proc = start_serve(tmp_path)
    try:
        client = LinkClient(StreamChannel(PipeStream(proc)))
        monkeypatch.setattr(pformat, "encode", lossy_encode)
        prof = pformat.Profile(pformat.sensor_id("ld06"), {"max_range": 7.25, "constraint_builder.min_score": 0.7123})
        with pytest.raises(link.LinkError, match=r"verify failed: the device runs max_range = 30\.0 \(wanted 7\.25\)"):
            link.push(client, prof, verify=True)
    finally:
        stop(proc)


def test_push_profile_sends_the_parameters_of_tune_profiles_old_layout(tmp_path: Path, capsys) -> None:
    """The reproduction of the bug: flat keys next to `sensor:` and a `tuning:` block."""
    proc = start_serve(tmp_path, control="pty://", sensor="sim_lidar")
    try:
        pty = wait_for(lambda: proc.stderr.readline().decode(), what="the pty path").split()[1]
        link_url = f"serial://{pty}?baud=115200"
        old = tmp_path / "tuned.yaml"
        old.write_text("sensor: sim_lidar\nconstraint_builder.min_score: 0.7123\nmax_range: 7.25\n"
                       "tuning: {budget: 4, space: two, error: {observed_m: 0.05}}\n")
        empty = tmp_path / "empty.yaml"
        empty.write_text("sensor: sim_lidar\ntuning: {budget: 4}\n")
        assert pushcli.main_push(["--link", link_url, str(empty)]) == 1
        assert "holds no parameters" in capsys.readouterr().err
        typo = tmp_path / "typo.yaml"
        typo.write_text("sensor: sim_lidar\nconstraint_builder.min_scor: 0.7\n")
        assert pushcli.main_push(["--link", link_url, str(typo)]) == 1
        assert ("unknown parameter 'constraint_builder.min_scor' (nearest valid key: constraint_builder.min_score)"
                in capsys.readouterr().err)
        assert pushcli.main_push(["--link", link_url, "--verify", str(old)]) == 0
        assert "2 parameters, sequence 1 stored" in capsys.readouterr().out
        running = tmp_path / "running.yaml"
        assert pushcli.main_get(["--link", link_url, "--out", str(running)]) == 0
        got = ptext.read_profile(running)
        assert got.params == {"max_range": 7.25, "constraint_builder.min_score": 0.7123}  # shortest float32 text
        assert pushcli.main_push(["--link", link_url, "--allow-empty", str(empty)]) == 0
    finally:
        stop(proc)
