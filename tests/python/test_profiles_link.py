"""The profile link end to end against the C device side (rs_profile_tool serve: rs_device with the
core, the A/B store in a file, the link server): pushes, every NACK, retries through a lossy link,
the push-profile / get-profile commands over a pty, and the CAN path over python-can's virtual bus."""

from __future__ import annotations

import subprocess
import threading
from pathlib import Path

import pytest
from _profiles_helpers import (
    LossyStream,
    PipeStream,
    start_serve,
    stop,
    tool_path,
    wait_for,
)
from rangeslam.profiles import format as pformat
from rangeslam.profiles import link, schema
from rangeslam.profiles import push as pushcli
from rangeslam.profiles import text as ptext
from rangeslam.profiles.link import LinkClient, NackError, StreamChannel

LD06 = schema.SENSORS["ld06"]


@pytest.fixture
def device(tmp_path: Path):
    proc = start_serve(tmp_path)
    yield proc
    stop(proc)


def client_for(proc, lossy: tuple[float, float, int] | None = None, **kw) -> tuple[LinkClient, object]:
    stream = PipeStream(proc)
    if lossy:
        stream = LossyStream(stream, *lossy)
    return LinkClient(StreamChannel(stream), **kw), stream


def test_push_commits_and_get_returns_the_same_bytes(device) -> None:
    client, _ = client_for(device)
    info = client.info()
    assert (info.sensor_id, info.running_seq, info.source) == (LD06, 0, "board default")
    prof = pformat.Profile(LD06, {"max_range": 6.5, "submaps.num_range_data": 40})
    seq, stored = link.push(client, prof, verify=True)
    assert (seq, stored) == (1, True)
    assert client.info().running_seq == 1 and client.info().source == "stored"
    back = pformat.decode(client.get_profile(), expected_sensor=LD06)
    assert back.seq == 1 and back.params == pytest.approx({"max_range": 6.5, "submaps.num_range_data": 40})
    # the same profile again (a lost COMMIT_R, or a second push of the same file with its seq) is idempotent
    prof.seq = 1
    assert link.push(client, prof) == (1, False)
    st = client.status()
    assert st.running_seq == 1 and st.pending  # no scan yet: the switch is still pending


def test_every_bad_profile_gets_its_specific_nack_and_changes_nothing(device) -> None:
    client, _ = client_for(device)
    link.push(client, pformat.Profile(LD06, {"max_range": 6.0}, 5))
    before = client.get_profile()

    def nack_of(blob: bytes) -> NackError:
        client.put_profile(blob)
        with pytest.raises(NackError) as exc:
            client.commit(blob)
        return exc.value

    wrong = pformat.encode(pformat.Profile(schema.SENSORS["rplidar_a1"], {"max_range": 7.0}, 6))
    assert nack_of(wrong).name == "WRONG_SENSOR"
    corrupt = bytearray(pformat.encode(pformat.Profile(LD06, {"max_range": 7.0}, 6)))
    corrupt[-1] ^= 0xFF
    assert nack_of(bytes(corrupt)).name == "PROFILE_CRC"
    # a value the host would refuse, forced past host validation
    blob = bytearray(pformat.encode(pformat.Profile(LD06, {"constraint_builder.min_score": 0.6}, 6)))
    import struct
    import zlib
    struct.pack_into("<f", blob, 24, 1.5)
    struct.pack_into("<I", blob, len(blob) - 4, zlib.crc32(bytes(blob[:-4])))
    err = nack_of(bytes(blob))
    assert err.name == "BAD_VALUE" and err.detail == 52 and "constraint_builder.min_score" in str(err)
    assert nack_of(pformat.encode(pformat.Profile(LD06, {"max_range": 7.0}, 4))).name == "STALE"
    assert nack_of(pformat.encode(pformat.Profile(LD06, {"capacity.max_nodes": 900000}, 7))).name == "NO_MEMORY"
    assert client.get_profile() == before
    assert client.info().running_seq == 5


@pytest.mark.parametrize("drop,flip,seed", [(0.01, 0.0, 1), (0.0, 0.01, 2), (0.008, 0.008, 3)])
def test_bit_flips_and_dropped_bytes_are_recovered_by_retries(device, drop: float, flip: float, seed: int) -> None:
    client, stream = client_for(device, lossy=(drop, flip, seed), timeout_s=0.15, retries=40)
    # ~250 bytes of parameters that do not change the memory the device needs: two PUT chunks
    params = {k.name: pformat.f32(k.min + 0.25 * (min(k.max, 1e4) - k.min)) for k in schema.KEYS
              if k.type == "f32" and ("weight" in k.name or k.name.startswith(("motion_filter.", "rbpf.s")))}
    assert len(params) >= 15
    prof = pformat.Profile(LD06, params)
    prof.config()
    seq, _ = link.push(client, prof)
    assert seq == 1
    assert stream.dropped + stream.flipped > 0, "the lossy link must actually lose bytes"
    assert client.resends > 0
    clean, _ = client_for(device)
    assert clean.info().running_seq == 1
    assert pformat.decode(clean.get_profile()).params == pytest.approx(prof.params)


def test_no_device_gives_a_clear_timeout() -> None:
    class Silent:
        timeout = 0.05

        def write(self, data: bytes) -> None:
            pass

        def read(self, n: int) -> bytes:
            return b""

        def close(self) -> None:
            pass

    client = LinkClient(StreamChannel(Silent()), timeout_s=0.05, retries=2)
    with pytest.raises(link.LinkError, match="no answer from the device after 3 attempts"):
        client.info()
    assert client.resends == 2


def test_push_and_get_profile_commands_over_a_pty(tmp_path: Path, capsys) -> None:
    proc = start_serve(tmp_path, control="pty://")
    try:
        line = wait_for(lambda: proc.stderr.readline().decode(), what="the pty path")
        pty = line.split()[1]
        good = tmp_path / "good.yaml"
        good.write_text("format: rangeslam-profile/1\nsensor: ld06\nparams:\n  max_range: 7.25\n")
        assert pushcli.main_push(["--link", f"serial://{pty}?baud=115200", "--verify", str(good)]) == 0
        assert "sequence 1 stored" in capsys.readouterr().out
        other = tmp_path / "other.yaml"
        other.write_text("format: rangeslam-profile/1\nsensor: rplidar_a1\nparams:\n  max_range: 7\n")
        assert pushcli.main_push(["--link", f"serial://{pty}", str(other)]) == 1
        assert "rplidar_a1" in capsys.readouterr().err
        stale = tmp_path / "stale.yaml"
        stale.write_text("format: rangeslam-profile/1\nsensor: ld06\nsequence: 1\nparams:\n  max_range: 5\n")
        assert pushcli.main_push(["--link", f"serial://{pty}", str(stale)]) == 3
        assert "STALE" in capsys.readouterr().err
        out = tmp_path / "running.yaml"
        assert pushcli.main_get(["--link", f"serial://{pty}", "--out", str(out)]) == 0
        got = ptext.read_profile(out)
        assert got.sequence == 1 and got.params["max_range"] == pytest.approx(7.25)
        assert pushcli.main_push(["--link", "serial:///dev/does-not-exist", str(good)]) == 1
        assert "cannot open" in capsys.readouterr().err
    finally:
        stop(proc)


def test_push_over_can_isotp_on_a_virtual_bus(tmp_path: Path) -> None:
    can = pytest.importorskip("can")
    exe = tool_path("rs_profile_tool")
    from _profiles_helpers import SMALL_BOARD
    proc = subprocess.Popen([str(exe), "serve", "--control", "stdio://?framing=can", "--sensor", "ld06",
                             "--arena", str(2 << 20), "--store", str(tmp_path / "slots.bin"), *SMALL_BOARD],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    # The device's side of the bus: frames between python-can's virtual bus and the C ISO-TP.
    bus_dev = can.Bus(interface="virtual", channel="rs-profile-test")
    stop_flag = threading.Event()
    frames = {"to_device": 0, "from_device": 0}

    def bus_to_device() -> None:
        while not stop_flag.is_set():
            m = bus_dev.recv(timeout=0.05)
            if m is not None and m.arbitration_id == 0x7E0:
                proc.stdin.write(f"{m.arbitration_id:03X}#{bytes(m.data).hex().upper()}\n".encode())
                proc.stdin.flush()
                frames["to_device"] += 1

    def device_to_bus() -> None:
        for raw in proc.stdout:
            ident, _, data = raw.decode().strip().partition("#")
            bus_dev.send(can.Message(arbitration_id=int(ident, 16), data=bytes.fromhex(data), is_extended_id=False))
            frames["from_device"] += 1

    threads = [threading.Thread(target=bus_to_device, daemon=True), threading.Thread(target=device_to_bus, daemon=True)]
    for t in threads:
        t.start()
    try:
        from rangeslam.profiles.transports import open_link
        ch = open_link("can://rs-profile-test?interface=virtual&txid=0x7E0&rxid=0x7E8")
        client = LinkClient(ch, timeout_s=0.5, retries=4)
        prof = pformat.Profile(LD06, {"max_range": 9.5, "constraint_builder.min_score": 0.61})
        assert link.push(client, prof, verify=True) == (1, True)
        assert client.info().running_seq == 1
        ch.close()
        assert frames["to_device"] > 10 and frames["from_device"] > 5  # multi-frame ISO-TP both ways
    finally:
        stop_flag.set()
        err = stop(proc)
        bus_dev.shutdown()
    assert "commits 1" in err
