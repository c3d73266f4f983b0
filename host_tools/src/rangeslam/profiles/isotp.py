"""ISO-TP (ISO 15765-2) over classic CAN, normal addressing, for the host side of the profile link:
the same framing as drivers/src/link/isotp.c (SF/FF/CF/FC, frames padded to 8 bytes with 0xCC)."""

from __future__ import annotations

import time

PAD = 0xCC


class IsoTpError(Exception):
    pass


class IsoTp:
    """One endpoint over a python-can bus: send(pdu) blocks until sent, recv(timeout) returns a PDU."""

    def __init__(self, bus, tx_id: int = 0x7E0, rx_id: int = 0x7E8, timeout_s: float = 1.0) -> None:
        self.bus, self.tx_id, self.rx_id, self.timeout_s = bus, tx_id, rx_id, timeout_s
        self.sequence_errors = 0

    def _send_frame(self, data: bytes) -> None:
        import can

        payload = bytes(data) + bytes([PAD]) * (8 - len(data))
        self.bus.send(can.Message(arbitration_id=self.tx_id, data=payload, is_extended_id=self.tx_id > 0x7FF))

    def _recv_frame(self, deadline: float):
        while (left := deadline - time.monotonic()) > 0:
            m = self.bus.recv(timeout=left)
            if m is not None and m.arbitration_id == self.rx_id and len(m.data) > 0:
                return bytes(m.data)
        return None

    def send(self, pdu: bytes) -> None:
        if not 0 < len(pdu) <= 4095:
            raise IsoTpError(f"PDU of {len(pdu)} bytes")
        if len(pdu) <= 7:
            self._send_frame(bytes([len(pdu)]) + pdu)
            return
        self._send_frame(bytes([0x10 | (len(pdu) >> 8), len(pdu) & 0xFF]) + pdu[:6])
        sent, sn = 6, 1
        while sent < len(pdu):
            fc = self._recv_frame(time.monotonic() + self.timeout_s)
            if fc is None:
                raise IsoTpError("no flow control from the device")
            if fc[0] >> 4 != 3:
                continue
            status = fc[0] & 0x0F
            if status == 1:  # wait
                continue
            if status != 0:
                raise IsoTpError("device refused the PDU (flow control overflow)")
            block, st_min = fc[1], fc[2]
            gap = st_min / 1000.0 if st_min <= 0x7F else ((st_min - 0xF0) / 10000.0 if 0xF1 <= st_min <= 0xF9 else 0.127)
            count = 0
            while sent < len(pdu) and (block == 0 or count < block):
                self._send_frame(bytes([0x20 | sn]) + pdu[sent: sent + 7])
                sent += 7
                sn = (sn + 1) & 0x0F
                count += 1
                if gap:
                    time.sleep(gap)

    def recv(self, timeout_s: float) -> bytes | None:
        deadline = time.monotonic() + timeout_s
        while True:
            f = self._recv_frame(deadline)
            if f is None:
                return None
            pci = f[0] >> 4
            if pci == 0:
                n = f[0] & 0x0F
                if 0 < n <= 7 and len(f) > n:
                    return f[1: n + 1]
                continue
            if pci != 1:
                continue
            total = ((f[0] & 0x0F) << 8) | f[1]
            buf = bytearray(f[2:8])
            self._send_frame(bytes([0x30, 0, 0]))
            sn = 1
            while len(buf) < total:
                cf = self._recv_frame(time.monotonic() + self.timeout_s)
                if cf is None:
                    return None
                if cf[0] >> 4 != 2:
                    continue
                if cf[0] & 0x0F != sn:
                    self.sequence_errors += 1
                    break
                buf += cf[1: 1 + min(7, total - len(buf))]
                sn = (sn + 1) & 0x0F
            else:
                return bytes(buf)
