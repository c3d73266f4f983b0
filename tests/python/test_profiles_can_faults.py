"""Faults on the CAN / ISO-TP path, as the pty path has them (test_profiles_link.py): frames dropped,
bits flipped (as if past CAN's CRC: a broken gateway, a serial line to an slcan adapter), frames
duplicated and reordered, in both directions, and the device's controller going bus-off. The device is
the C side (rs_profile_tool serve: rs_device, the C ISO-TP and link server); the host is push-profile's
own code (can-isotp on python-can's virtual bus). A push either completes with the device running
exactly the pushed bytes, or fails with a clear error while the device runs its previous profile:
never anything else."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
from _profiles_helpers import CanBridge
from rangeslam.profiles import format as pformat
from rangeslam.profiles import link, schema
from rangeslam.profiles.link import LinkClient, LinkError

can = pytest.importorskip("can")
LD06 = schema.SENSORS["ld06"]
# Every key at a value off default: a transfer of several ISO-TP PDUs, each of many frames.
BIG = {"max_range": 9.25, "min_range": 0.05, "submaps.num_range_data": 44, "constraint_builder.min_score": 0.62,
       "optimize_every_n_nodes": 77, "motion_filter.max_angle_radians": 0.02}


def client_on(channel: str, retries: int = 8) -> LinkClient:
    from rangeslam.profiles.transports import open_link

    ch = open_link(f"can://{channel}?interface=virtual&txid=0x7E0&rxid=0x7E8")
    return LinkClient(ch, timeout_s=0.3, retries=retries)


def running(client: LinkClient) -> bytes:
    return client.get_profile()


@pytest.mark.parametrize("faults", [
    {"drop": 0.03}, {"flip": 0.03}, {"dup": 0.05}, {"reorder": 0.05},
    {"drop": 0.02, "flip": 0.005, "dup": 0.02, "reorder": 0.02},
], ids=["drop", "flip", "dup", "reorder", "all"])
@pytest.mark.parametrize("seed", [1, 2])
def test_pushes_over_faulty_can_complete_with_the_exact_bytes(tmp_path: Path, faults: dict, seed: int) -> None:
    channel = f"rs-can-faults-{seed}-{'-'.join(faults)}"
    bridge = CanBridge(tmp_path, channel, seed=seed, **faults)
    client = client_on(channel)
    try:
        for i in range(3):
            prof = pformat.Profile(LD06, {**BIG, "max_range": 6.0 + i})
            seq, _ = link.push(client, prof, verify=True)
            assert running(client) == pformat.encode(prof, seq=seq)
    finally:
        client.ch.close()
        err = bridge.close()
    injected = sum(bridge.counts[k] for k in faults)
    print(f"{faults} seed {seed}: {bridge.counts}, host resends {client.resends}; {err.strip()}")
    assert injected > 0, bridge.counts  # the faults did happen
    assert "commits 3" in err


def test_bus_off_during_a_push_recovers_and_a_long_one_fails_clearly(tmp_path: Path) -> None:
    bridge = CanBridge(tmp_path, "rs-can-busoff")
    client = client_on("rs-can-busoff")
    try:
        first = pformat.Profile(LD06, {**BIG, "max_range": 7.0})
        # the controller goes bus-off for 1 s a few frames into the transfer
        trigger = threading.Thread(target=lambda: (
            _wait(lambda: bridge.counts["to_device"] > 6), bridge.bus_off(1.0)), daemon=True)
        trigger.start()
        seq, stored = link.push(client, first, verify=True)
        assert stored and running(client) == pformat.encode(first, seq=seq)
        assert bridge.counts["bus_off"] == 1 and client.resends > 0

        # off for longer than every resend: a clear error, and the device keeps its profile
        short = LinkClient(client.ch, timeout_s=0.2, retries=3)
        bridge.bus_off(3.0)
        with pytest.raises(LinkError, match="no answer from the device after 4 attempts"):
            link.push(short, pformat.Profile(LD06, {**BIG, "max_range": 8.0}))
        _wait(lambda: time.monotonic() > bridge.off_until, 5.0)
        assert running(client) == pformat.encode(first, seq=seq)
        again = pformat.Profile(LD06, {**BIG, "max_range": 8.0})
        seq2, _ = link.push(client, again, verify=True)
        assert seq2 == seq + 1 and running(client) == pformat.encode(again, seq=seq2)
    finally:
        client.ch.close()
        err = bridge.close()
    assert "commits 2" in err


def _wait(pred, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            raise AssertionError("timed out")
        time.sleep(0.01)


def test_signed_pushes_over_faulty_can_are_taken_and_tampering_still_refused(tmp_path: Path) -> None:
    from rangeslam.profiles import signing

    _, _, pub = signing.generate(tmp_path / "robot.key")
    key = signing.load_private_key(tmp_path / "robot.key")
    bridge = CanBridge(tmp_path, "rs-can-faults-signed", seed=7, drop=0.02, flip=0.01, dup=0.02, reorder=0.02)
    client = client_on("rs-can-faults-signed")
    try:
        assert client.key(pub)[0] == pub
        for i in range(3):
            prof = pformat.Profile(LD06, {**BIG, "max_range": 5.0 + i})
            seq, _ = link.push(client, prof, verify=True, signer=lambda b: signing.block(key, b))
            assert running(client) == pformat.encode(prof, seq=seq)
        with pytest.raises(link.NackError, match="UNSIGNED"):
            link.push(client, pformat.Profile(LD06, {**BIG, "max_range": 11.0}))
    finally:
        client.ch.close()
        err = bridge.close()
    assert "commits 3" in err and sum(bridge.counts[k] for k in ("drop", "flip", "dup", "reorder")) > 0
