"""The profile link, host side (docs/protocols/profile-link.md): messages, COBS framing, and a client
that retries every request until it gets an answer, so lost, corrupted or dropped bytes are survived.

A *channel* moves whole messages: ``send(msg: bytes)`` and ``recv(timeout_s) -> bytes | None``.
StreamChannel frames them for byte streams (serial, USB bulk, pipes); transports.CanChannel uses
ISO-TP. Requests are idempotent on the device, so resending after a timeout is always safe.
"""

from __future__ import annotations

import struct
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from cobs import cobs

from ..errors import RangeslamError
from . import format as pformat

INFO, PUT, COMMIT, GET, STATUS, KEY = 0x01, 0x02, 0x03, 0x04, 0x05, 0x06
CAP_SIGNED, CAP_KEY_SET = 0x10, 0x20
RESPONSE, NACK = 0x80, 0xEE
SOURCES = {0: "none", 1: "board default", 2: "stored"}

# NACK code -> (name, what it means for the user). Codes are stable on the wire.
NACKS: dict[int, tuple[str, str]] = {
    1: ("BAD_REQUEST", "the device did not understand the request (protocol mismatch?)"),
    2: ("OFFSET", "a chunk arrived out of order; the transfer restarts"),
    3: ("TOO_LARGE", "the profile is larger than the device accepts"),
    4: ("INCOMPLETE", "COMMIT before every chunk arrived"),
    5: ("TRANSFER_CRC", "the bytes the device received differ from the ones sent"),
    6: ("PROFILE_CRC", "the profile's CRC-32 is wrong: the file is corrupted"),
    7: ("TRUNCATED", "the profile is shorter than its header declares"),
    8: ("VERSION", "the device does not read this profile format version"),
    9: ("PARSE", "the profile is malformed"),
    10: ("WRONG_SENSOR", "the profile was made for another sensor than the device's"),
    11: ("BAD_VALUE", "a parameter is outside its bounds or breaks a cross-field rule"),
    12: ("STALE", "the profile's sequence number is not newer than the one running"),
    13: ("NO_MEMORY", "the profile's capacities need more memory than the device's arena"),
    14: ("STORAGE", "the device could not write its flash; the running profile stays"),
    15: ("UNSUPPORTED", "the device does not support this request"),
    16: ("UNSIGNED", "the device has a signing key and the profile is not signed (push-profile --sign KEY)"),
    17: ("WRONG_KEY", "the profile is signed by another key than the one provisioned on the device"),
    18: ("BAD_SIGNATURE", "the signature does not verify: the profile changed after signing, or it is forged"),
    19: ("KEY_SET", "the device already holds another signing key (a key is set once)"),
}
MAX_MESSAGE = 256


class LinkError(RangeslamError):
    """The device could not be reached or answered nonsense."""


class NackError(RangeslamError):
    """The device refused a request; `name` is the NACK code's name, `detail` its detail field."""

    def __init__(self, request: int, code: int, detail: int, key_name: str | None = None) -> None:
        name, meaning = NACKS.get(code, (f"CODE_{code}", "unknown refusal"))
        self.request, self.code, self.detail, self.name = request, code, detail, name
        extra = ""
        if name == "BAD_VALUE" and key_name:
            extra = f" (parameter {key_name}, id {detail})"
        elif name == "BAD_VALUE" or name == "PARSE":
            extra = f" (key id {detail})" if detail else ""
        elif name == "STALE":
            extra = f" (device runs sequence ...{detail:04x}; use a larger --seq or omit it)"
        elif name == "VERSION":
            extra = f" (profile major version {detail})"
        elif name in ("OFFSET", "INCOMPLETE"):
            extra = f" (device holds {detail} bytes)"
        super().__init__(f"device refused: {name}: {meaning}{extra}")


# ---- COBS + CRC-32 frames -------------------------------------------------------------------

def frame(msg: bytes) -> bytes:
    return cobs.encode(msg + struct.pack("<I", zlib.crc32(msg))) + b"\x00"


class Deframer:
    """Splits a byte stream into messages; corrupt frames are counted and dropped."""

    def __init__(self) -> None:
        self.buf = bytearray()
        self.bad_frames = 0

    def feed(self, data: bytes) -> list[bytes]:
        msgs = []
        for b in data:
            if b != 0:
                if len(self.buf) < 2 * MAX_MESSAGE:
                    self.buf.append(b)
                continue
            if self.buf:
                try:
                    raw = cobs.decode(bytes(self.buf))
                    if len(raw) >= 6 and zlib.crc32(raw[:-4]) == struct.unpack("<I", raw[-4:])[0]:
                        msgs.append(raw[:-4])
                    else:
                        self.bad_frames += 1
                except cobs.DecodeError:
                    self.bad_frames += 1
            self.buf.clear()
        return msgs


class Channel(Protocol):
    def send(self, msg: bytes) -> None: ...
    def recv(self, timeout_s: float) -> bytes | None: ...
    def close(self) -> None: ...


class StreamChannel:
    """Messages over a byte stream object with write(bytes) and read(n) honouring its own timeout
    (a pyserial Serial, or anything shaped like it)."""

    def __init__(self, port) -> None:
        self.port = port
        self.deframer = Deframer()
        self.pending: list[bytes] = []

    def send(self, msg: bytes) -> None:
        self.port.write(b"\x00" + frame(msg))  # the leading 0 resynchronises a confused receiver

    def recv(self, timeout_s: float) -> bytes | None:
        deadline = time.monotonic() + timeout_s
        while not self.pending:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            self.port.timeout = min(left, 0.05)
            data = self.port.read(256)
            if data:
                self.pending += self.deframer.feed(data)
        return self.pending.pop(0)

    def close(self) -> None:
        self.port.close()


# ---- the client ------------------------------------------------------------------------------

@dataclass
class DeviceInfo:
    protocol: int
    format_major: int
    format_minor: int
    source: str
    sensor_id: int
    running_seq: int
    running_crc: int
    max_profile_bytes: int
    max_chunk: int
    capabilities: int


@dataclass
class DeviceStatus:
    running_seq: int
    active_seq: int
    source: str
    pending: bool
    generation: int
    scans: int
    nodes: int
    x_m: float
    y_m: float
    yaw_rad: float
    submaps: int
    loop_closures: int
    beams_out_of_range: int
    beams_in: int
    scans_rejected: int
    arena_used: int
    capacity_errors: int


class LinkClient:
    """Requests with retries: each is resent after `timeout_s` up to `retries` times."""

    def __init__(self, channel: Channel, timeout_s: float = 0.3, retries: int = 8,
                 log: Callable[[str], None] | None = None) -> None:
        self.ch, self.timeout_s, self.retries = channel, timeout_s, retries
        self.token = 0
        self.resends = 0
        self.log = log or (lambda _msg: None)
        # Over CAN a message has no CRC of its own (the bus's CRC guards each frame), so a frame
        # corrupted past it reaches the other side: answers that only a corrupted request or
        # response explains are then resent like lost ones, and answers are cross-checked.
        self.lossy = not getattr(channel, "checks_integrity", True)

    def request(self, typ: int, body: bytes = b"") -> bytes:
        self.token = (self.token + 1) & 0xFF
        msg = bytes([typ, self.token]) + body
        for attempt in range(self.retries + 1):
            if attempt:
                self.resends += 1
                self.log(f"no answer to request 0x{typ:02x}, resending ({attempt}/{self.retries})")
            self.ch.send(msg)
            deadline = time.monotonic() + self.timeout_s
            while (left := deadline - time.monotonic()) > 0:
                rsp = self.ch.recv(left)
                if rsp is None:
                    break
                if len(rsp) < 2 or rsp[1] != self.token:
                    continue  # a late answer to an earlier attempt
                if rsp[0] == NACK and len(rsp) >= 6:
                    req, code, detail = rsp[2], rsp[3], struct.unpack_from("<H", rsp, 4)[0]
                    last = NackError(req, code, detail, _key_name(detail))
                    if self.lossy and (req != typ or code == 1) and attempt < self.retries:
                        break  # BAD_REQUEST, or a NACK of another request: a corrupted message
                    raise last
                if rsp[0] == typ | RESPONSE:
                    return rsp[2:]
                if self.lossy and attempt < self.retries:
                    break
                raise LinkError(f"unexpected response type 0x{rsp[0]:02x} to request 0x{typ:02x}")
        raise LinkError(f"no answer from the device after {self.retries + 1} attempts "
                        f"({self.timeout_s:.2f} s each): is it running and is the link URL right?")

    def info(self) -> DeviceInfo:
        """INFO; on a lossy link, asked until two answers agree (the sequence and sensor id steer a push)."""
        got = self._info()
        for _ in range(3 if self.lossy else 0):
            again = self._info()
            if again == got:
                break
            got = again
        return got

    def _info(self) -> DeviceInfo:
        b = self.request(INFO)
        if len(b) < 24:
            raise LinkError(f"INFO response of {len(b)} bytes is too short")
        proto, major, minor, source, sid, seq, crc, max_p, max_c, caps = struct.unpack_from("<BBBBIIIHHI", b)
        return DeviceInfo(proto, major, minor, SOURCES.get(source, str(source)), sid, seq, crc, max_p, max_c, caps)

    def put_profile(self, blob: bytes, chunk: int = 128) -> None:
        total = len(blob)
        off = 0
        while off < total:
            n = min(chunk, total - off)
            try:
                b = self.request(PUT, struct.pack("<HH", off, total) + blob[off: off + n])
            except NackError as exc:
                if exc.name == "OFFSET":  # the device dropped the transfer (timeout): restart
                    off = 0
                    continue
                raise
            staged = struct.unpack_from("<H", b)[0]
            off = max(off + n, 0) if staged >= off + n else staged

    def commit(self, blob: bytes) -> tuple[int, bool]:
        b = self.request(COMMIT, struct.pack("<HI", len(blob), zlib.crc32(blob)))
        seq, stored = struct.unpack_from("<IB", b)
        return seq, bool(stored)

    def get_profile(self) -> bytes:
        """The running profile; read again (up to 5 times) while its own CRC-32 does not match, which
        only a corrupted GET answer explains."""
        for _ in range(5):
            blob = self._get_profile()
            if len(blob) < 8 or zlib.crc32(blob[:-4]) == struct.unpack("<I", blob[-4:])[0]:
                return blob
            self.log("GET returned a profile with a bad CRC, reading it again")
        return blob

    def _get_profile(self) -> bytes:
        out = bytearray()
        total = None
        while total is None or len(out) < total:
            b = self.request(GET, struct.pack("<HH", len(out), 128))
            off, total = struct.unpack_from("<HH", b)
            if off != len(out):
                raise LinkError(f"GET answered offset {off}, asked {len(out)}")
            out += b[4:]
            if len(b) == 4 and len(out) < total:
                raise LinkError("GET returned no data before the end of the profile")
        return bytes(out)

    def key(self, public_key: bytes | None = None) -> tuple[bytes | None, bool]:
        """KEY: asks for the device's signing key, or provisions public_key (set once). Returns
        (the key the device holds or None, whether this request wrote it)."""
        body = b"" if public_key is None else bytes([1]) + public_key
        b = self.request(KEY, body)
        if len(b) < 34:
            raise LinkError(f"KEY response of {len(b)} bytes is too short")
        return (bytes(b[2:34]) if b[0] == 1 else None), bool(b[1])

    def status(self) -> DeviceStatus:
        b = self.request(STATUS)
        if len(b) < 60:
            raise LinkError(f"STATUS response of {len(b)} bytes is too short")
        v = struct.unpack_from("<IIBBHIIfffIIIIIII", b)
        return DeviceStatus(v[0], v[1], SOURCES.get(v[2], str(v[2])), bool(v[3]), v[4], v[5], v[6], v[7], v[8],
                            v[9], v[10], v[11], v[12], v[13], v[14], v[15], v[16])


def _key_name(key_id: int) -> str | None:
    for k in pformat.schema.KEYS:
        if k.id == key_id:
            return k.name
    return None


def push(client: LinkClient, profile: pformat.Profile, verify: bool = False,
         signer: Callable[[bytes], bytes] | None = None) -> tuple[int, bool]:
    """INFO, encode (sequence = running + 1 unless the profile fixes one), PUT, COMMIT[, GET: every
    parameter of the profile as the device holds it (float32), then the bytes].
    signer(blob) gives the signature block sent after the blob (signing.block).
    Returns (sequence, stored) where stored is False when the device already ran this profile."""
    info = client.info()
    if info.sensor_id != profile.sensor_id:
        raise pformat.ProfileError(
            "RS_ERR_WRONG_SENSOR",
            f"profile is for sensor {pformat.sensor_name(profile.sensor_id)} but the device has "
            f"{pformat.sensor_name(info.sensor_id)}")
    seq = profile.seq if profile.seq is not None else (info.running_seq + 1) & 0xFFFFFFFF
    blob = pformat.encode(profile, seq=seq)
    if len(blob) > info.max_profile_bytes:
        raise pformat.ProfileError("RS_ERR_CAPACITY", f"profile of {len(blob)} bytes exceeds the device's "
                                                      f"{info.max_profile_bytes}")
    sent = blob + signer(blob) if signer is not None else blob
    got_seq, stored = _transfer(client, sent, seq, min(128, info.max_chunk))
    # "already running" after a COMMIT whose first answer was lost: an earlier attempt stored it
    stored = stored or info.running_crc != struct.unpack("<I", blob[-4:])[0]
    if verify:
        back = client.get_profile()
        wrong = pformat.mismatches(profile.params, pformat.decode(back, expected_sensor=info.sensor_id))
        if wrong:
            raise LinkError("verify failed: the device runs " + "; ".join(wrong))
        if back != blob:
            raise LinkError("verify failed: the device's running profile differs from the one pushed")
    return got_seq, stored


# NACKs that say the device holds other bytes than were sent: the transfer is sent again.
_RESEND_TRANSFER = ("TRANSFER_CRC", "INCOMPLETE")


def _transfer(client: LinkClient, sent: bytes, seq: int, chunk: int, attempts: int = 3) -> tuple[int, bool]:
    """PUT every chunk, then COMMIT; the whole transfer again when the device's staged bytes differ
    from the ones sent, and (lossy links) the COMMIT again when its answer names another sequence."""
    for attempt in range(attempts):
        client.put_profile(sent, chunk=chunk)
        try:
            got_seq, stored = client.commit(sent)
            for _ in range(3 if client.lossy else 0):
                if got_seq == seq:
                    break
                again, stored_again = client.commit(sent)  # idempotent: stored 0 once it ran
                got_seq, stored = again, stored or stored_again
            return got_seq, stored
        except NackError as exc:
            if exc.name not in _RESEND_TRANSFER or attempt == attempts - 1:
                raise
            client.log(f"COMMIT refused {exc.name}: sending the transfer again")
    raise AssertionError("unreachable")
