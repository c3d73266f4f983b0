"""Signed profiles end to end: keys from `rangeslam keygen`, provisioning, and the C device's refusals
(UNSIGNED, WRONG_KEY, BAD_SIGNATURE for a tampered byte, STALE for a replayed older sequence) and
acceptance of a correctly signed push, over pipes (rs_profile_tool serve), a pty (rangeslamd with
push-profile and provision-key) and CAN frames (ISO-TP on python-can's virtual bus)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import pytest
import yaml
from _profiles_helpers import CanBridge, Daemon, PipeStream, start_serve, stop, wait_for
from cryptography.hazmat.primitives.asymmetric.ed25519 import Ed25519PublicKey
from rangeslam import cli
from rangeslam.profiles import format as pformat
from rangeslam.profiles import link, schema, signing
from rangeslam.profiles import push as pushcli
from rangeslam.profiles import text as ptext
from rangeslam.profiles.link import LinkClient, NackError, StreamChannel

LD06 = schema.SENSORS["ld06"]


def keygen(tmp: Path, name: str, capsys) -> tuple[Path, bytes]:
    assert cli.main(["keygen", "--out", str(tmp / name)]) == 0
    printed = capsys.readouterr().out.strip()
    pub = signing.load_public_key(tmp / f"{name}.pub")
    assert printed == signing.public_text(pub)
    return tmp / name, pub


def tampered(blob: bytes, sig_block: bytes) -> bytes:
    """One parameter byte changed and the profile's own CRC fixed: only the signature can tell."""
    b = bytearray(blob)
    b[24] ^= 0x01  # the first TLV's value
    b[-4:] = struct.pack("<I", zlib.crc32(bytes(b[:-4])))
    return bytes(b) + sig_block


def commit_raw(client: LinkClient, transfer: bytes) -> tuple[int, bool]:
    client.put_profile(transfer)
    return client.commit(transfer)


def nack_of(fn) -> str:
    with pytest.raises(NackError) as exc:
        fn()
    return exc.value.name


def test_keygen_writes_an_owner_only_private_key_and_refuses_to_overwrite(tmp_path: Path, capsys) -> None:
    key, pub = keygen(tmp_path, "robot.key", capsys)
    assert key.stat().st_mode & 0o777 == 0o600
    assert key.read_text().startswith("-----BEGIN PRIVATE KEY-----")
    assert signing.load_public_key(key) == pub  # a private key file gives its public key too
    assert cli.main(["keygen", "--out", str(key)]) == 1
    assert "refusing to overwrite" in capsys.readouterr().err
    # a signature block verifies with the public key alone (any Ed25519 implementation)
    blob = pformat.encode(pformat.Profile(LD06, {"max_range": 6.0}), seq=3)
    blk = signing.block(signing.load_private_key(key), blob)
    assert len(blk) == 80 and blk[:4] == b"RSSG" and blk[4] == 1 and blk[8:16] == pub[:8]
    Ed25519PublicKey.from_public_bytes(pub).verify(blk[16:], blob)


def test_c_device_refuses_unsigned_wrong_key_tampered_and_replayed_and_takes_a_signed_push(
        tmp_path: Path, capsys) -> None:
    key_path, pub = keygen(tmp_path, "robot.key", capsys)
    other_path, _ = keygen(tmp_path, "other.key", capsys)
    key, other = signing.load_private_key(key_path), signing.load_private_key(other_path)

    def sign(blob: bytes) -> bytes:
        return signing.block(key, blob)

    proc = start_serve(tmp_path)
    try:
        client = LinkClient(StreamChannel(PipeStream(proc)))
        info = client.info()
        assert info.capabilities & link.CAP_SIGNED and not info.capabilities & link.CAP_KEY_SET
        assert client.key() == (None, False)
        # before provisioning the device behaves as always: unsigned profiles run
        assert link.push(client, pformat.Profile(LD06, {"max_range": 6.0})) == (1, True)
        assert client.key(pub) == (pub, True)
        assert client.key(pub) == (pub, False)  # a retried KEY writes nothing
        assert nack_of(lambda: client.key(signing.public_bytes(other))) == "KEY_SET"
        assert client.info().capabilities & link.CAP_KEY_SET

        prof = pformat.Profile(LD06, {"max_range": 7.5, "submaps.num_range_data": 40}, seq=5)
        assert nack_of(lambda: link.push(client, prof)) == "UNSIGNED"
        assert nack_of(lambda: link.push(client, prof, signer=lambda b: signing.block(other, b))) == "WRONG_KEY"
        blob = pformat.encode(prof, seq=5)
        assert nack_of(lambda: commit_raw(client, tampered(blob, sign(blob)))) == "BAD_SIGNATURE"
        assert client.info().running_seq == 1  # none of them ran
        assert link.push(client, prof, verify=True, signer=sign) == (5, True)
        assert client.get_profile() == blob  # the device stores the profile; the signature was for the link
        assert link.push(client, prof, signer=sign) == (5, False)  # a retried push is idempotent
    finally:
        err = stop(proc)
    assert "commits 2" in err, err

    proc = start_serve(tmp_path)  # a power cycle: the key and the profile are in the store file
    try:
        client = LinkClient(StreamChannel(PipeStream(proc)))
        assert client.key() == (pub, False) and client.info().running_seq == 5
        newer = pformat.Profile(LD06, {"max_range": 8.5}, seq=7)
        assert link.push(client, newer, signer=sign) == (7, True)
        older = pformat.Profile(LD06, {"max_range": 7.5, "submaps.num_range_data": 40}, seq=5)
        assert nack_of(lambda: link.push(client, older, signer=sign)) == "STALE"  # a replay of seq 5
        assert client.info().running_seq == 7
    finally:
        stop(proc)


def test_provision_key_and_push_profile_sign_over_a_pty_to_rangeslamd(tmp_path: Path, capsys) -> None:
    key, pub = keygen(tmp_path, "robot.key", capsys)
    other, _ = keygen(tmp_path, "other.key", capsys)
    d = Daemon(tmp_path, "--sensor", "sim://apartment?hz=10&laps=1&pace=0", "--wait-profile-at", "20",
               "--status-every", "0")
    pty = d.wait("control")["pty"]
    url = f"serial://{pty}?baud=115200"
    d.wait("waiting")
    assert cli.main(["provision-key", "--link", url, "--query"]) == 0
    assert "holds no signing key" in capsys.readouterr().out
    assert cli.main(["provision-key", "--link", url, str(tmp_path / "robot.key.pub")]) == 0
    assert signing.public_text(pub) + " provisioned" in capsys.readouterr().out
    assert cli.main(["provision-key", "--link", url, str(tmp_path / "other.key.pub")]) == 1
    assert "KEY_SET" in capsys.readouterr().err
    good = tmp_path / "good.yaml"
    good.write_text("format: rangeslam-profile/1\nsensor: sim_lidar\nparams:\n  max_range: 9.0\n")
    assert pushcli.main_push(["--link", url, str(good)]) == 3
    err = capsys.readouterr().err
    assert "UNSIGNED" in err and "--sign" in err and "Traceback" not in err
    assert pushcli.main_push(["--link", url, "--sign", str(other), str(good)]) == 3
    assert "WRONG_KEY" in capsys.readouterr().err
    assert pushcli.main_push(["--link", url, "--sign", str(key), "--verify", "--json", str(good)]) == 0
    assert yaml.safe_load(capsys.readouterr().out)["stored"] is True
    d.finish()
    assert d.proc.returncode == 0, d.proc.stderr.read()
    assert [e["seq"] for e in d.of("commit")] == [1]
    assert d.wait("done", timeout=1)["link_nacks"] == 3  # KEY_SET, UNSIGNED, WRONG_KEY


def test_tune_profile_sign_writes_a_file_that_push_profile_sends_as_signed(tmp_path: Path, capsys) -> None:
    from rangeslam.tuning.cli import main as tune

    key, pub = keygen(tmp_path, "robot.key", capsys)
    space = {"name": "s1", "parameters": [{"name": "max_range", "low": 4.0, "high": 12.0, "type": "real"}]}
    (tmp_path / "space.yaml").write_text(yaml.safe_dump(space))
    (tmp_path / "D.yaml").write_text(yaml.safe_dump({"sensor": "ld06", "datasets": [
        {"name": "a", "log": "a.log", "gt": "a.yaml"}]}))
    out = tmp_path / "P.yaml"
    assert tune(["--space", str(tmp_path / "space.yaml"), "--data", str(tmp_path / "D.yaml"), "--budget", "3",
                 "--out", str(out), "--runner", "synthetic", "--quiet", "--no-baseline", "--sign", str(key),
                 "--sequence", "1000"]) == 0
    doc = ptext.read_profile(out)
    assert doc.sequence == 1000 and doc.metadata["signature"]["key_id"] == pub[:8].hex()
    blob = pformat.encode(doc.device_profile(), seq=1000)
    Ed25519PublicKey.from_public_bytes(pub).verify(bytes.fromhex(doc.metadata["signature"]["value"]), blob)

    proc = start_serve(tmp_path, control="pty://")
    try:
        pty = wait_for(lambda: proc.stderr.readline().decode(), what="the pty path").split()[1]
        url = f"serial://{pty}?baud=115200"
        assert cli.main(["provision-key", "--link", url, str(tmp_path / "robot.key.pub")]) == 0
        assert pushcli.main_push(["--link", url, "--seq", "1001", str(out)]) == 1
        assert "break the signature" in capsys.readouterr().err
        assert pushcli.main_push(["--link", url, "--verify", str(out)]) == 0  # as written: its seq, its signature
        assert "sequence 1000 stored" in capsys.readouterr().out
        edited = tmp_path / "edited.yaml"
        edited.write_text(out.read_text().replace("sequence: 1000", "sequence: 1002"))
        assert pushcli.main_push(["--link", url, str(edited)]) == 3
        assert "BAD_SIGNATURE" in capsys.readouterr().err
    finally:
        stop(proc)


def test_signed_push_over_can_isotp_refusals_and_acceptance(tmp_path: Path, capsys) -> None:
    pytest.importorskip("can")
    from rangeslam.profiles.transports import open_link

    key_path, pub = keygen(tmp_path, "robot.key", capsys)
    key = signing.load_private_key(key_path)
    bridge = CanBridge(tmp_path, "rs-signed-test")
    try:
        ch = open_link("can://rs-signed-test?interface=virtual&txid=0x7E0&rxid=0x7E8")
        client = LinkClient(ch, timeout_s=0.5, retries=4)
        assert client.key(pub) == (pub, True)
        prof = pformat.Profile(LD06, {"max_range": 9.5}, seq=3)
        assert nack_of(lambda: link.push(client, prof)) == "UNSIGNED"
        blob = pformat.encode(prof, seq=3)
        assert nack_of(lambda: commit_raw(client, tampered(blob, signing.block(key, blob)))) == "BAD_SIGNATURE"
        assert link.push(client, prof, verify=True, signer=lambda b: signing.block(key, b)) == (3, True)
        older = pformat.Profile(LD06, {"max_range": 8.0}, seq=2)
        assert nack_of(lambda: link.push(client, older, signer=lambda b: signing.block(key, b))) == "STALE"
        ch.close()
    finally:
        err = bridge.close()
    assert "commits 1" in err
