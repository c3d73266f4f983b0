"""Opening a profile link by URL (DESIGN.md §9):

  serial:///dev/ttyUSB0?baud=115200   pyserial; also any pyserial URL such as loop://
  loop://                             pyserial's loopback (tests of the framing only)
  can://vcan0[?interface=socketcan&txid=0x7E0&rxid=0x7E8]   python-can + ISO-TP; interface=virtual
                                      for python-can's in-process bus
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


def _int(q: dict[str, list[str]], key: str, default: int) -> int:
    try:
        return int(q[key][0], 0) if key in q else default
    except ValueError:
        raise InputError(f"link URL parameter {key}={q[key][0]!r} is not a number") from None


class CanChannel:
    """Messages as ISO-TP PDUs (can-isotp) on a python-can bus: normal addressing, frames padded to 8
    bytes with 0xCC and no flow-control limits, as drivers/src/link/isotp.c expects and answers."""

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
        except (isotp.BlockingSendFailure, ValueError) as exc:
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
    if scheme in ("serial", "loop"):
        import serial

        try:
            if scheme == "loop":
                port = serial.serial_for_url("loop://", timeout=0.05)
            else:
                path = parts.path or parts.netloc
                if not path:
                    raise InputError(f"{url}: serial URL needs a device path, e.g. serial:///dev/ttyUSB0?baud=115200")
                port = serial.Serial(path, baudrate=_int(q, "baud", 115200), timeout=0.05)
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
        return CanChannel(bus, _int(q, "txid", 0x7E0), _int(q, "rxid", 0x7E8))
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
