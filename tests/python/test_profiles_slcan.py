"""The host side of the CAN link through a USB-CAN adapter speaking slcan (can:///dev/ttyX?interface=slcan):
the URL form, the ASCII frames python-can writes for an ISO-TP request, and an answer read back. The
adapter is a pty whose other end this test plays; the full path to rangeslamd on kernel SocketCAN
is `make hil-can-profile` (tests/hil/can_profile_push.py)."""

from __future__ import annotations

import os
import select
import time

import pytest
from rangeslam.errors import InputError
from rangeslam.profiles.link import LinkError
from rangeslam.profiles.transports import open_link

pytest.importorskip("can")


def read_until(fd: int, n_cr: int, timeout_s: float = 2.0) -> bytes:
    """Bytes from fd until n_cr carriage returns have arrived."""
    out = b""
    deadline = time.monotonic() + timeout_s
    while out.count(b"\r") < n_cr and time.monotonic() < deadline:
        r, _, _ = select.select([fd], [], [], 0.05)
        if r:
            out += os.read(fd, 256)
    return out


@pytest.fixture
def adapter():
    master, slave = os.openpty()
    yield master, os.ttyname(slave)
    os.close(master)
    os.close(slave)


def test_slcan_url_carries_isotp_frames_as_slcan_ascii(adapter) -> None:
    master, path = adapter
    ch = open_link(f"can://{path}?interface=slcan&bitrate=500000&settle=0&txid=0x7E0&rxid=0x7E8")
    try:
        # opening: close, 500 kbit/s (S6), open -- the commands a real adapter needs
        opening = read_until(master, 4)
        assert opening.startswith(b"C\rS6\r") and opening.endswith(b"O\r"), opening
        ch.send(bytes([0x01, 0x2A]))  # a 2-byte request: one ISO-TP single frame, padded to 8
        assert read_until(master, 1) == b"t7E0802012ACCCCCCCCCC\r"
        os.write(master, b"t7E8403812A07\r")  # the device's single frame: 3 bytes
        assert ch.recv(1.0) == bytes([0x81, 0x2A, 0x07])
        os.write(master, b"t7E1403812A07\r")  # another id is not for this link
        assert ch.recv(0.2) is None
    finally:
        ch.close()


def test_slcan_url_errors_are_clear(tmp_path) -> None:
    with pytest.raises(InputError, match="needs a channel"):
        open_link("can://?interface=slcan")
    with pytest.raises(InputError, match="settle"):
        open_link("can:///dev/null?interface=slcan&settle=soon")
    with pytest.raises(LinkError, match="cannot open"):
        open_link(f"can://{tmp_path}/no-such-adapter?interface=slcan&settle=0")
