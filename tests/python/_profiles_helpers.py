"""Shared pieces of the profile tests: the native programs, pipes as byte streams, a lossy link."""

from __future__ import annotations

import json
import os
import queue
import random
import select
import subprocess
import threading
import time
from pathlib import Path

import pytest
from rangeslam import native

# A device small enough to init quickly: capacities of the MCU board's apartment profile.
SMALL_BOARD = ["capacity.max_beams=800", "capacity.max_nodes=160", "capacity.max_constraints=256",
               "capacity.max_stored_points=8192", "submaps.max_cells_side=112",
               "constraint_builder.grid_size=256"]


def tool_path(name: str) -> Path:
    try:
        return native.binary(name)
    except native.NativeError as exc:
        pytest.skip(f"{exc}")


def tool(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run([str(tool_path("rs_profile_tool")), *args], capture_output=True, text=True, timeout=60,
                          check=False)
    if check and proc.returncode != 0:
        raise AssertionError(f"rs_profile_tool {' '.join(args)} failed: {proc.stdout} {proc.stderr}")
    return proc


def tool_json(*args: str) -> dict:
    proc = tool(*args, check=False)
    return json.loads(proc.stdout.strip().splitlines()[-1])


class PipeStream:
    """A subprocess's stdin/stdout as a pyserial-like stream (write, read with .timeout)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.timeout = 0.05
        os.set_blocking(proc.stdout.fileno(), False)

    def write(self, data: bytes) -> None:
        self.proc.stdin.write(data)
        self.proc.stdin.flush()

    def read(self, n: int) -> bytes:
        r, _, _ = select.select([self.proc.stdout], [], [], self.timeout)
        if not r:
            return b""
        return self.proc.stdout.read(n) or b""

    def close(self) -> None:
        pass


class LossyStream:
    """Wraps a stream: each byte, in both directions, is dropped or gets one bit flipped with the
    given probability (seeded, so a failure reproduces)."""

    def __init__(self, inner, drop: float, flip: float, seed: int) -> None:
        self.inner, self.drop, self.flip = inner, drop, flip
        self.rng = random.Random(seed)
        self.dropped = self.flipped = 0

    @property
    def timeout(self) -> float:
        return self.inner.timeout

    @timeout.setter
    def timeout(self, v: float) -> None:
        self.inner.timeout = v

    def _mangle(self, data: bytes) -> bytes:
        out = bytearray()
        for b in data:
            r = self.rng.random()
            if r < self.drop:
                self.dropped += 1
                continue
            if r < self.drop + self.flip:
                self.flipped += 1
                b ^= 1 << self.rng.randrange(8)
            out.append(b)
        return bytes(out)

    def write(self, data: bytes) -> None:
        self.inner.write(self._mangle(data))

    def read(self, n: int) -> bytes:
        return self._mangle(self.inner.read(n))

    def close(self) -> None:
        self.inner.close()


def start_serve(tmp_path: Path, *extra: str, control: str = "stdio://", sensor: str = "ld06",
                arena: int = 2 << 20) -> subprocess.Popen:
    exe = tool_path("rs_profile_tool")
    return subprocess.Popen([str(exe), "serve", "--control", control, "--sensor", sensor, "--arena", str(arena),
                             "--store", str(tmp_path / "slots.bin"), *SMALL_BOARD, *extra],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def stop(proc: subprocess.Popen) -> str:
    if proc.poll() is None:
        proc.terminate()
    try:
        _, err = proc.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
    return err.decode(errors="replace") if isinstance(err, bytes) else (err or "")


def wait_for(pred, timeout_s: float = 10.0, what: str = "condition"):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


class Daemon:
    """rangeslamd with its control port on a pty (state in tmp), its JSON reports collected."""

    def __init__(self, tmp: Path, *args: str) -> None:
        exe = tool_path("rangeslamd")
        self.proc = subprocess.Popen([str(exe), "--control", "pty://", "--state-dir", str(tmp), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.events: queue.Queue[dict] = queue.Queue()
        self.all: list[dict] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            if line.startswith("{"):
                ev = json.loads(line)
                self.all.append(ev)
                self.events.put(ev)

    def wait(self, name: str, timeout: float = 60.0) -> dict:
        while True:
            try:
                ev = self.events.get(timeout=timeout)
            except queue.Empty:
                self.proc.kill()
                raise AssertionError(f"rangeslamd sent no {name!r} event; stderr: {self.proc.stderr.read()}") from None
            if ev["event"] == name:
                return ev

    def of(self, name: str) -> list[dict]:
        return [e for e in self.all if e["event"] == name]

    def finish(self, timeout: float = 120.0) -> None:
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()


class CanBridge:
    """rs_profile_tool serve with its control on CAN frames as text lines (`7E0#0102...`), bridged to
    python-can's virtual bus `channel`, so the host's can:// link reaches the C ISO-TP and link server
    without SocketCAN. Faults, host to device and back, each drawn per frame (seeded):
      drop      frame lost
      flip      one bit of one data byte flipped (what CAN's own CRC would catch on a real bus: the
                device sees a corrupt frame, as after a controller that passes errors through)
      dup       frame delivered twice
      reorder   frame held back and delivered after the next one
    bus_off(seconds): the device's controller leaves the bus (every frame both ways lost), then
    recovers, as a CAN controller does after 128 x 11 recessive bits."""

    def __init__(self, tmp_path: Path, channel: str, *extra: str, drop: float = 0.0, flip: float = 0.0,
                 dup: float = 0.0, reorder: float = 0.0, seed: int = 1, store: str = "slots.bin") -> None:
        import can

        exe = tool_path("rs_profile_tool")
        self.proc = subprocess.Popen([str(exe), "serve", "--control", "stdio://?framing=can", "--sensor", "ld06",
                                      "--arena", str(2 << 20), "--store", str(tmp_path / store), *SMALL_BOARD,
                                      *extra],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.rates = {"drop": drop, "flip": flip, "dup": dup, "reorder": reorder}
        self.rng = random.Random(seed)
        self.lock = threading.Lock()
        self.counts = {k: 0 for k in ("to_device", "from_device", "drop", "flip", "dup", "reorder", "bus_off")}
        self.off_until = 0.0
        self.held: dict[str, list] = {"down": [], "up": []}
        self.stop_flag = threading.Event()
        self.threads = [threading.Thread(target=self._down, daemon=True),
                        threading.Thread(target=self._up, daemon=True)]
        for t in self.threads:
            t.start()

    def bus_off(self, seconds: float) -> None:
        self.off_until = time.monotonic() + seconds
        self.counts["bus_off"] += 1

    def _faults(self, direction: str, ident: int, data: bytes) -> list[tuple[int, bytes]]:
        """The frames to deliver now for one frame sent."""
        with self.lock:
            if time.monotonic() < self.off_until:
                return []
            r = self.rng.random
            if r() < self.rates["drop"]:
                self.counts["drop"] += 1
                return []
            if data and r() < self.rates["flip"]:
                self.counts["flip"] += 1
                b = bytearray(data)
                b[self.rng.randrange(len(b))] ^= 1 << self.rng.randrange(8)
                data = bytes(b)
            out = [(ident, data)]
            if r() < self.rates["dup"]:
                self.counts["dup"] += 1
                out.append((ident, data))
            held, self.held[direction] = self.held[direction], []
            if r() < self.rates["reorder"]:
                self.counts["reorder"] += 1
                self.held[direction] = out
                return held
            return out + held

    def _down(self) -> None:
        while not self.stop_flag.is_set():
            m = self.bus.recv(timeout=0.05)
            if m is None or m.arbitration_id != 0x7E0:
                continue
            for ident, data in self._faults("down", m.arbitration_id, bytes(m.data)):
                try:
                    self.proc.stdin.write(f"{ident:03X}#{data.hex().upper()}\n".encode())
                    self.proc.stdin.flush()
                except (BrokenPipeError, ValueError):
                    return
                self.counts["to_device"] += 1

    def _up(self) -> None:
        import can

        for raw in self.proc.stdout:
            ident, _, data = raw.decode().strip().partition("#")
            for i, d in self._faults("up", int(ident, 16), bytes.fromhex(data)):
                self.bus.send(can.Message(arbitration_id=i, data=d, is_extended_id=False))
                self.counts["from_device"] += 1

    def close(self) -> str:
        self.stop_flag.set()
        err = stop(self.proc)
        self.bus.shutdown()
        return err
