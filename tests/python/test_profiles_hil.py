"""HIL over a pty: rangeslamd (host_sim board, simulated LD06 stream through the real parser, the SLAM
core) receives profiles from push-profile over pyserial, refuses bad ones with their NACK, switches
at a scan boundary, and the map built after the switch carries the new parameters."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _profiles_helpers import Daemon
from rangeslam.profiles import push as pushcli

PROFILES = Path(__file__).resolve().parents[1] / "data" / "profiles"  # shared with the other HIL test
PROFILE_GOOD = (PROFILES / "hil-coarse.yaml").read_text()
PROFILE_WRONG_SENSOR = PROFILE_GOOD.replace("sim_lidar", "ld06")
PROFILE_TOO_BIG = (PROFILES / "hil-too-big.yaml").read_text()


def push(pty: str, path: Path, *extra: str) -> int:
    return pushcli.main_push(["--link", f"serial://{pty}?baud=115200", *extra, str(path)])


def read_yaml_resolution(path: Path) -> float:
    for line in path.read_text().splitlines():
        if line.startswith("resolution:"):
            return float(line.split(":")[1])
    raise AssertionError(f"{path} has no resolution")


def test_rangeslamd_takes_a_pushed_profile_and_the_new_map_shows_it(tmp_path: Path, capsys) -> None:
    d = Daemon(tmp_path, "--sensor", "sim://apartment?hz=10&laps=1&pace=0", "--map-out", str(tmp_path / "map"),
               "--wait-profile-at", "150", "--status-every", "0")
    start = d.wait("start")
    assert (start["running_seq"], start["source"]) == (0, 1)
    pty = d.wait("control")["pty"]
    d.wait("waiting")
    for name, text, code, word in [("wrong.yaml", PROFILE_WRONG_SENSOR, 1, "sensor"),
                                   ("big.yaml", PROFILE_TOO_BIG, 3, "NO_MEMORY")]:
        (tmp_path / name).write_text(text)
        assert push(pty, tmp_path / name) == code
        assert word in capsys.readouterr().err
    (tmp_path / "good.yaml").write_text(PROFILE_GOOD)
    assert push(pty, tmp_path / "good.yaml", "--verify", "--json") == 0
    res = json.loads(capsys.readouterr().out)
    assert res["sequence"] == 1 and res["stored"] and res["running_seq"] == 1
    d.finish()
    assert d.proc.returncode == 0, d.proc.stderr.read()

    assert [e["seq"] for e in d.of("commit")] == [1]  # the refused ones changed nothing
    (switch,) = d.of("switch")
    assert switch["active_seq"] == 1 and switch["generation"] == 2 and switch["scan"] == 151
    before, after = d.of("map")
    print(f"map before switch: {before}\nmap after switch: {after}")
    assert before["generation"] == 1 and after["generation"] == 2 and after["active_seq"] == 1
    assert read_yaml_resolution(Path(before["path"]).with_suffix(".yaml")) == pytest.approx(0.05)
    assert read_yaml_resolution(Path(after["path"]).with_suffix(".yaml")) == pytest.approx(0.1)
    assert before["max_range"] == pytest.approx(12.0) and after["max_range"] == pytest.approx(3.0)
    assert before["beams_out_of_range"] == 0
    assert after["beams_out_of_range"] > 0.2 * after["beams_in"]
    assert after["occupied_cells"] > 50  # still a map, at the new resolution
    done = d.wait("done", timeout=1)
    assert done["generation"] == 2 and done["link_nacks"] == 1  # wrong sensor is caught by the host first

    # the stored profile survives a restart of the device
    d2 = Daemon(tmp_path, "--sensor", "sim://apartment?hz=10&laps=1&pace=1", "--status-every", "0")
    start2 = d2.wait("start")
    d2.proc.terminate()
    d2.finish()
    assert (start2["running_seq"], start2["source"]) == (1, 2)
