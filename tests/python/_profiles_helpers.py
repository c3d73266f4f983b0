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
