"""One vocabulary across C and Python: link URL schemes and keys, and sensor names."""

from __future__ import annotations

import subprocess
import zlib

import pytest
from _profiles_helpers import tool_path
from rangeslam.commands._drivers_common import SENSORS, sensor_arg
from rangeslam.errors import InputError
from rangeslam.profiles import format as pformat
from rangeslam.profiles import keys
from rangeslam.profiles.link import LinkError
from rangeslam.profiles.transports import LoopStream, open_link


def test_loop_draws_the_c_loops_faults() -> None:
    """The same input, seed and rates as test_loop_faults_match_the_hosts_loop in
    tests/c/test_drv_golden.c, which pins the same figures for drivers/src/proto/loop.c."""
    loop = LoopStream(drop_ppm=20000, flip_ppm=30000, seed=7)
    loop.write(bytes((i * 7) & 0xFF for i in range(4096)))
    out = b""
    while chunk := loop.read(100):
        out += chunk
    assert (len(out), loop.dropped, loop.flipped, zlib.crc32(out)) == (4014, 82, 111, 0x9C2F12E8)


def test_loop_url_takes_the_c_keys_and_fails_after_n_bytes() -> None:
    ch = open_link("loop://?fail_after=40&seed=3")
    ch.send(b"hello")
    assert ch.recv(0.2) == b"hello"
    ch.send(bytes(64))
    with pytest.raises(LinkError, match="failed after 40 bytes"):
        ch.recv(0.2)


@pytest.mark.parametrize("url, message", [
    ("loop://?dorp_ppm=5", "unknown loop:// parameter 'dorp_ppm'"),
    ("loop://?drop_ppm=2000000", "drop_ppm and flip_ppm at most 1000000"),
    ("can://vcan0?interface=virtual&txid=0x7E0&isotp_tx=0x7E1", "txid=0x7E0 and isotp_tx=0x7E1 disagree"),
    ("can://vcan0?interface=virtual&tx=0x7E0", "unknown can:// parameter 'tx'"),
    ("serial:///dev/null?baudrate=9600", "unknown serial:// parameter 'baudrate'"),
])
def test_link_urls_refuse_what_they_would_drop(url: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        open_link(url)


def test_can_url_takes_the_c_sides_old_isotp_keys() -> None:
    pytest.importorskip("can")
    pytest.importorskip("isotp")
    ch = open_link("can://rs-transports-test?interface=virtual&isotp_tx=0x7E0&isotp_rx=0x7E8")
    try:
        assert (ch.stack.address.get_tx_arbitration_id(), ch.stack.address.get_rx_arbitration_id()) == (0x7E0, 0x7E8)
    finally:
        ch.close()


def test_one_sensor_name_on_both_sides_with_the_old_spellings_as_aliases(tmp_path) -> None:
    usage = subprocess.run([str(tool_path("rs_decode"))], capture_output=True, text=True, check=False).stderr
    assert usage.split("sensors:")[1].split() == list(SENSORS)
    cap = tmp_path / "empty.cap"
    cap.write_bytes(b"RSCAP\r\n\x1a\x01\x00\x10\x00\x00\x00\x00\x00")
    for old, new in keys.SENSOR_ALIASES.items():
        proc = subprocess.run([str(tool_path("rs_decode")), "--sensor", old, "--json", str(cap)],
                              capture_output=True, text=True, check=True)
        assert f'"sensor": "{new}"' in proc.stdout  # the C registry resolves the same alias
        assert sensor_arg(old) == new
    # profile sensor names: the drivers' models spelled the same, and the old spellings still read
    for name in ("ydlidar_x4", "tf03_can"):
        assert name in SENSORS and pformat.sensor_id(name) == pformat.sensor_id(sensor_arg(name))
    assert pformat.sensor_id("tf03") == pformat.sensor_id("tf03_can")
    assert pformat.sensor_id("ydlidar-x4") == pformat.sensor_id("ydlidar_x4")
