"""Opening a profile link by URL (DESIGN.md §9). The schemes and query keys mean what they mean to
the C drivers (drivers/include/rsdrv/rs_transport.h); an unknown key is an error, never dropped.

  serial:///dev/ttyUSB0?baud=115200[&dtr=0]   pyserial; dtr=0 clears DTR
  loop://[?size=N&drop_ppm=P&flip_ppm=P&fail_after=N&seed=S&us_per_byte=U]
                                      in memory: what is written is read back, with the C loop://'s
                                      reproducible faults (same keys, same xorshift32 sequence);
                                      us_per_byte (the C side's virtual clock) has no effect here
  can://vcan0[?interface=socketcan&txid=0x7E0&rxid=0x7E8&fd=1]   python-can + ISO-TP; txid / rxid
                                      are the ids this side sends / receives on, as in C (where
                                      the device says rxid=0x7E0&txid=0x7E8); the C side's old
                                      isotp_tx / isotp_rx are accepted; interface=virtual for
                                      python-can's in-process bus
  can:///dev/ttyACM0?interface=slcan[&bitrate=500000&baud=115200&settle=2]   a USB-CAN adapter
                                      speaking slcan (CANable, ...); settle = seconds to wait after
                                      opening the port (python-can's default 2, for adapters that reset)
  usb://VID:PID[?ep_out=0x01&ep_in=0x81]   pyusb bulk endpoints, COBS frames as on serial
"""

from __future__ import annotations

import time
from urllib.parse import parse_qs, urlsplit

from ..errors import InputError
from .link import Channel, Deframer, LinkError, StreamChannel, frame

#: query keys of each scheme (C's spelling, drivers/include/rsdrv/rs_transport.h)
KEYS: dict[str, tuple[str, ...]] = {
    "serial": ("baud", "dtr"),
    "loop": ("size", "drop_ppm", "flip_ppm", "fail_after", "seed", "us_per_byte"),
    "can": ("interface", "txid", "rxid", "isotp_tx", "isotp_rx", "fd", "bitrate", "baud", "settle"),
    "usb": ("ep_out", "ep_in"),
}


def _int(q: dict[str, list[str]], key: str, default: int) -> int:
    try:
        return int(q[key][0], 0) if key in q else default
    except ValueError:
        raise InputError(f"link URL parameter {key}={q[key][0]!r} is not a number") from None


def _check_keys(url: str, scheme: str, q: dict[str, list[str]]) -> None:
    unknown = sorted(set(q) - set(KEYS.get(scheme, ())))
    if unknown:
        raise InputError(f"{url}: unknown {scheme}:// parameter {unknown[0]!r} (known: {', '.join(KEYS[scheme])})")


def _can_id(url: str, q: dict[str, list[str]], key: str, old: str, default: int) -> int:
    """txid / rxid, or the C side's old isotp_tx / isotp_rx; both with different values is an error."""
    new_v, old_v = _int(q, key, -1), _int(q, old, -1)
    if new_v >= 0 and old_v >= 0 and new_v != old_v:
        raise InputError(f"{url}: {key}=0x{new_v:X} and {old}=0x{old_v:X} disagree")
    return new_v if new_v >= 0 else old_v if old_v >= 0 else default


class LoopStream:
    """loop:// as drivers/src/proto/loop.c: bytes written are read back; each byte read is dropped
    (drop_ppm) or has one bit flipped (flip_ppm) by the same xorshift32 draws, and once fail_after
    bytes were delivered reads fail. Shaped like a pyserial port for StreamChannel."""

    def __init__(self, size: int = 1 << 20, drop_ppm: int = 0, flip_ppm: int = 0, fail_after: int = 0,
                 seed: int = 1) -> None:
        if size <= 0 or not 0 <= drop_ppm <= 1_000_000 or not 0 <= flip_ppm <= 1_000_000:
            raise InputError("loop://: size must be positive, drop_ppm and flip_ppm at most 1000000")
        self.size, self.drop_ppm, self.flip_ppm, self.fail_after = size, drop_ppm, flip_ppm, fail_after
        self.rng = (seed & 0xFFFFFFFF) or 1
        self.buf = bytearray()
        self.delivered = self.dropped = self.flipped = 0
        self.timeout = 0.0

    def _next(self) -> int:
        x = self.rng
        x ^= (x << 13) & 0xFFFFFFFF
        x ^= x >> 17
        x ^= (x << 5) & 0xFFFFFFFF
        self.rng = x
        return x

    def write(self, data: bytes) -> int:
        if len(data) > self.size - len(self.buf):
            raise LinkError(f"loop://: {len(data)} bytes do not fit ({self.size - len(self.buf)} free)")
        self.buf += data
        return len(data)

    def read(self, n: int) -> bytes:
        out = bytearray()
        while len(out) < n and self.buf:
            if self.fail_after and self.delivered >= self.fail_after:
                break
            b = self.buf.pop(0)
            if self.drop_ppm and self._next() % 1_000_000 < self.drop_ppm:
                self.dropped += 1
                continue
            if self.flip_ppm and self._next() % 1_000_000 < self.flip_ppm:
                b ^= 1 << (self._next() & 7)
                self.flipped += 1
            out.append(b)
            self.delivered += 1
        if not out and self.fail_after and self.delivered >= self.fail_after:
            raise LinkError(f"loop://: the link failed after {self.delivered} bytes (fail_after)")
        if not out and self.timeout:
            time.sleep(self.timeout)  # nothing more can arrive: a pyserial port would wait this long
        return bytes(out)

    def close(self) -> None:
        self.buf.clear()


class CanChannel:
    """Messages as ISO-TP PDUs (can-isotp) on a python-can bus: normal addressing, frames padded to 8
    bytes with 0xCC and no flow-control limits, as drivers/src/link/isotp.c expects and answers."""

    checks_integrity = False  # ISO-TP PDUs carry no CRC: LinkClient cross-checks answers

    def __init__(self, bus, tx_id: int, rx_id: int) -> None:
        import isotp

        mode = isotp.AddressingMode.Normal_29bits if max(tx_id, rx_id) > 0x7FF else isotp.AddressingMode.Normal_11bits
        self.bus = bus
        self.stack = isotp.CanStack(bus, address=isotp.Address(mode, txid=tx_id, rxid=rx_id),
                                    params={"tx_padding": 0xCC, "tx_data_min_length": 8, "blocksize": 0,
                                            "stmin": 0, "blocking_send": True})
        self.stack.start()

    def send(self, msg: bytes) -> None:
        import isotp

        try:
            self.stack.send(msg, send_timeout=2.0)
        except isotp.BlockingSendFailure:
            # The device's flow control was lost (or it is off the bus): a lost message, which the
            # client resends after its timeout like any other.
            return
        except ValueError as exc:
            raise LinkError(f"CAN: ISO-TP send failed: {exc}") from None

    def recv(self, timeout_s: float) -> bytes | None:
        data = self.stack.recv(block=True, timeout=timeout_s)
        return None if data is None else bytes(data)

    def close(self) -> None:
        self.stack.stop()
        self.bus.shutdown()


class UsbChannel:
    """Messages as COBS frames on a vendor bulk OUT / IN endpoint pair (pyusb device)."""

    def __init__(self, dev, ep_out: int, ep_in: int) -> None:
        self.dev, self.ep_out, self.ep_in = dev, ep_out, ep_in
        self.deframer = Deframer()
        self.pending: list[bytes] = []

    def send(self, msg: bytes) -> None:
        self.dev.write(self.ep_out, frame(msg))

    def recv(self, timeout_s: float) -> bytes | None:
        import usb.core

        deadline = time.monotonic() + timeout_s
        while not self.pending:
            left_ms = int((deadline - time.monotonic()) * 1000)
            if left_ms <= 0:
                return None
            try:
                data = bytes(self.dev.read(self.ep_in, 512, timeout=max(1, left_ms)))
            except usb.core.USBTimeoutError:
                return None
            self.pending += self.deframer.feed(data)
        return self.pending.pop(0)

    def close(self) -> None:
        import usb.util

        usb.util.dispose_resources(self.dev)


def open_link(url: str) -> Channel:
    """A message channel for url; InputError for a malformed URL, LinkError when it cannot be opened."""
    parts = urlsplit(url)
    q = parse_qs(parts.query)
    scheme = parts.scheme
    if scheme in KEYS:
        _check_keys(url, scheme, q)
    if scheme == "loop":
        return StreamChannel(LoopStream(_int(q, "size", 1 << 20), _int(q, "drop_ppm", 0), _int(q, "flip_ppm", 0),
                                        _int(q, "fail_after", 0), _int(q, "seed", 1)))
    if scheme == "serial":
        import serial

        path = parts.path or parts.netloc
        if not path:
            raise InputError(f"{url}: serial URL needs a device path, e.g. serial:///dev/ttyUSB0?baud=115200")
        try:
            port = serial.Serial(path, baudrate=_int(q, "baud", 115200), timeout=0.05)
            if "dtr" in q:
                port.dtr = bool(_int(q, "dtr", 1))  # dtr=0 clears DTR, as in C (RPLIDAR motor)
        except serial.SerialException as exc:
            raise LinkError(f"cannot open {url}: {exc}") from None
        return StreamChannel(port)
    if scheme == "can":
        import can

        interface = q.get("interface", ["socketcan"])[0]
        # can://can0 names an interface; can:///dev/ttyACM0 a serial device (slcan adapters)
        channel = parts.netloc + parts.path if parts.netloc else parts.path
        if interface != "slcan":
            channel = channel.lstrip("/")
        if not channel:
            raise InputError(f"{url}: CAN URL needs a channel, e.g. can://can0 or "
                             f"can:///dev/ttyACM0?interface=slcan")
        kwargs: dict[str, object] = {}
        if "bitrate" in q:
            kwargs["bitrate"] = _int(q, "bitrate", 500000)
        if _int(q, "fd", 0):
            kwargs["fd"] = True
        if interface == "slcan":
            kwargs["tty_baudrate"] = _int(q, "baud", 115200)
            if "settle" in q:
                try:
                    kwargs["sleep_after_open"] = float(q["settle"][0])
                except ValueError:
                    raise InputError(f"link URL parameter settle={q['settle'][0]!r} is not a number") from None
        try:
            bus = can.Bus(interface=interface, channel=channel, **kwargs)
        except (can.CanError, OSError, ValueError) as exc:
            raise LinkError(f"cannot open {url}: {exc}") from None
        return CanChannel(bus, _can_id(url, q, "txid", "isotp_tx", 0x7E0), _can_id(url, q, "rxid", "isotp_rx", 0x7E8))
    if scheme == "usb":
        try:
            import usb.core
        except ImportError:
            raise InputError("usb:// needs pyusb: pip install 'rangeslam[usb]'") from None
        try:
            vid, pid = (int(x, 16) for x in parts.netloc.split(":"))
        except ValueError:
            raise InputError(f"{url}: expected usb://VID:PID in hex, e.g. usb://1209:0001") from None
        dev = usb.core.find(idVendor=vid, idProduct=pid)
        if dev is None:
            raise LinkError(f"no USB device {vid:04x}:{pid:04x} found")
        return UsbChannel(dev, _int(q, "ep_out", 0x01), _int(q, "ep_in", 0x81))
    raise InputError(f"{url}: unknown link scheme {scheme!r} (serial://, loop://, can://, usb://)")
