#!/usr/bin/env python3
"""HIL over CAN: the profile push to rangeslamd on a real kernel SocketCAN interface.

Inside a QEMU (TCG) VM with a Debian kernel, rangeslamd (host_sim board, simulated LD06 stream through
the real parser and the core) serves its profile link over kernel ISO-TP on slcan0: the kernel slcan
line discipline on the VM's second serial port, which QEMU connects to a host pty. On the host that
pty is a USB-CAN adapter speaking slcan, and push-profile reaches the daemon through python-can's
slcan interface: can:///dev/pts/N?interface=slcan.

Checks: bad profiles get their specific NACK (or the host's refusal) and change nothing; the good
one is ACKed, verified by reading it back, reported as the running sequence; the daemon switches at
a scan boundary and the map built after the switch carries the new resolution and range limit; a
restart of the daemon comes up on the stored profile.

  can_profile_push.py OUT_DIR        (OUT_DIR holds vmlinuz and initramfs-profile.cpio.gz)
Exit 0 = pass, 1 = fail, 77 = this machine cannot run it (the message says why).
"""

from __future__ import annotations

import json
import os
import queue
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

SKIP = 77
WAIT_AT = 40  # scans before the daemon stops its sensor and waits for a profile
MAX_SCANS = 100
DAEMON_ARGS = [f"--wait-profile-at={WAIT_AT}", "--wait-timeout-ms=120000", "--grace-ms=2000",
               f"--max-scans={MAX_SCANS}", "--status-every=0"]

PROFILES = Path(__file__).resolve().parents[1] / "data" / "profiles"  # shared with the other HIL test
PROFILE_GOOD = (PROFILES / "hil-coarse.yaml").read_text()
PROFILE_WRONG_SENSOR = PROFILE_GOOD.replace("sim_lidar", "ld06")
PROFILE_TOO_BIG = (PROFILES / "hil-too-big.yaml").read_text()


def say(msg: str) -> None:
    print(f"hil-can-profile: {msg}", flush=True)


def skip(why: str) -> None:
    say(f"SKIPPED: {why}")
    sys.exit(SKIP)


class Failed(Exception):
    pass


def check(cond: bool, what: str) -> None:
    if not cond:
        raise Failed(what)
    say(f"PASS {what}")


class Vm:
    """The QEMU process: console lines (ttyS0) into a queue and a log file; ttyS1 is a host pty."""

    def __init__(self, out: Path, qemu: str) -> None:
        # rangeslamd's arguments reach the VM's init on the kernel command line (',' for ' ')
        append = f"console=ttyS0 quiet panic=-1 rs_args={','.join(a.replace('=', ',', 1) for a in DAEMON_ARGS)}"
        cmd = [qemu, "-accel", "tcg", "-m", "512", "-smp", "1", "-kernel", str(out / "vmlinuz"),
               "-initrd", str(out / "initramfs-profile.cpio.gz"), "-append", append,
               "-display", "none", "-monitor", "none", "-serial", "stdio", "-serial", "pty",
               "-no-reboot", "-nic", "none"]
        self.log = open(out / "console-profile.log", "w")  # noqa: SIM115 -- open as long as the VM runs
        self.lines: queue.Queue[str] = queue.Queue()
        self.events: list[dict] = []
        self.proc = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, errors="replace")
        self.started = time.monotonic()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for raw in self.proc.stdout:
            line = raw.replace("\r", "").rstrip("\n")
            self.log.write(line + "\n")
            self.log.flush()
            if line.startswith("{") and line.endswith("}"):
                try:
                    self.events.append(json.loads(line))
                except json.JSONDecodeError:
                    pass  # a kernel message cut into the line; the checks below would notice
            self.lines.put(line)

    def expect(self, pattern: str, timeout_s: float) -> re.Match[str]:
        deadline = time.monotonic() + timeout_s
        rx = re.compile(pattern)
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            m = rx.search(line)
            if m:
                return m
        raise Failed(f"no console line matching {pattern!r} within {timeout_s:.0f} s (log: {self.log.name})")

    def of(self, name: str) -> list[dict]:
        return [e for e in self.events if e.get("event") == name]

    def finish(self, timeout_s: float) -> None:
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise Failed(f"the VM did not power off within {timeout_s:.0f} s (log: {self.log.name})") from None


def push_cli(link: str, profile: Path, *extra: str) -> tuple[int, str, str, float]:
    """push-profile as a user runs it; returns (exit code, stdout, stderr, seconds)."""
    script = Path(sys.executable).parent / "push-profile"
    cmd = [str(script)] if script.is_file() else [
        sys.executable, "-c", "import sys; from rangeslam.profiles.push import main_push; sys.exit(main_push())"]
    t0 = time.monotonic()
    p = subprocess.run([*cmd, "--link", link, "--timeout", "1.5", *extra, str(profile)],
                       capture_output=True, text=True, timeout=120, check=False)
    return p.returncode, p.stdout, p.stderr, time.monotonic() - t0


def raw_nack(link: str, blob: bytes) -> str:
    """PUT + COMMIT of a blob as given (past the host's own checks); the device's NACK name."""
    from rangeslam.profiles.link import LinkClient, NackError
    from rangeslam.profiles.transports import open_link

    ch = open_link(link)
    try:
        client = LinkClient(ch, timeout_s=1.5, retries=4)
        client.info()
        try:
            client.put_profile(blob)
            client.commit(blob)
        except NackError as exc:
            return exc.name
        return "ACK"
    finally:
        ch.close()


def run(out: Path, qemu: str) -> None:
    from rangeslam.profiles import format as pformat
    from rangeslam.profiles import schema
    from rangeslam.profiles import text as ptext

    for name, text in [("good.yaml", PROFILE_GOOD), ("wrong.yaml", PROFILE_WRONG_SENSOR),
                       ("big.yaml", PROFILE_TOO_BIG)]:
        (out / name).write_text(text)
    vm = Vm(out, qemu)
    holder = -1
    try:
        pty = vm.expect(r"char device redirected to (/dev/pts/\d+) \(label serial1\)", 30).group(1)
        # Held open for the whole run, as a plugged-in adapter is: QEMU then never sees the
        # host side of the serial line disconnect between pushes.
        holder = os.open(pty, os.O_RDWR | os.O_NOCTTY)
        iface = vm.expect(r"^=== SLCAN (\S+)", 60).group(1)
        check(bool(iface), f"kernel slcan interface {iface} on the VM's ttyS1 (host {pty})")
        vm.expect(r'"event":"waiting"', 120)
        boot_s = time.monotonic() - vm.started
        link = f"can://{pty}?interface=slcan&bitrate=500000&settle=0"

        rc, _, err, _ = push_cli(link, out / "big.yaml")
        check(rc == 3 and "NO_MEMORY" in err, f"capacities over the arena: NACK NO_MEMORY ({err.strip()})")
        rc, _, err, _ = push_cli(link, out / "wrong.yaml")
        check(rc == 1 and "sensor" in err, f"wrong sensor refused before sending ({err.strip()})")

        good = ptext.read_profile(out / "good.yaml").device_profile()
        other = pformat.Profile(sensor_id=schema.SENSORS["ld06"], params=dict(good.params))
        name = raw_nack(link, pformat.encode(other, seq=1))
        check(name == "WRONG_SENSOR", f"a blob for another sensor sent anyway: NACK {name}")
        corrupt = bytearray(pformat.encode(good, seq=1))
        corrupt[-6] ^= 0x10  # a payload bit: the transfer is intact, the profile's own CRC is not
        name = raw_nack(link, bytes(corrupt))
        check(name == "PROFILE_CRC", f"a corrupted profile: NACK {name}")

        rc, sout, err, push_s = push_cli(link, out / "good.yaml", "--verify", "--json")
        check(rc == 0, f"push-profile --verify over slcan -> SocketCAN -> ISO-TP exits 0 ({err.strip()})")
        res = json.loads(sout.strip().splitlines()[-1])
        check(res["sequence"] == 1 and res["stored"] and res["running_seq"] == 1 and res["verified"],
              f"ACK: sequence 1 stored, read back byte for byte, device reports sequence 1 ({res})")
        vm.finish(240)
    finally:
        if holder >= 0:
            os.close(holder)
        if vm.proc.poll() is None:
            vm.proc.kill()
            vm.proc.wait()
    total_s = time.monotonic() - vm.started
    vm.log.close()
    log = (out / "console-profile.log").read_text()
    check("=== DAEMON rc=0" in log, "rangeslamd in the VM exited 0")
    m = re.search(r"=== CANSTATS rx=(\d+) tx=(\d+)", log)
    check(m is not None and int(m.group(1)) > 0 and int(m.group(2)) > 0,
          f"the link went through the VM's SocketCAN interface: "
          f"{m.group(1) if m else '?'} frames in, {m.group(2) if m else '?'} out")
    check([e["seq"] for e in vm.of("commit")] == [1], "one commit, sequence 1: the refused profiles changed nothing")
    switches = vm.of("switch")
    check(len(switches) == 1 and switches[0]["active_seq"] == 1 and switches[0]["generation"] == 2
          and switches[0]["scan"] == WAIT_AT + 1, f"switch at the next scan boundary ({switches})")
    first_run = vm.events[: vm.events.index(vm.of("done")[0])] if vm.of("done") else vm.events
    maps = [e for e in first_run if e.get("event") == "map"]
    check(len(maps) == 2, f"a map before and after the switch ({len(maps)})")
    before, after = maps
    say(f"map before switch: {before}")
    say(f"map after switch:  {after}")
    check(before["generation"] == 1 and before["resolution"] == 0.05 and before["max_range"] == 12.0
          and before["beams_out_of_range"] == 0, "map before: board default (0.05 m cells, 12 m range)")
    check(after["generation"] == 2 and after["active_seq"] == 1 and after["resolution"] == 0.1
          and after["max_range"] == 3.0, "map after: the pushed profile's 0.1 m cells and 3 m range")
    frac = after["beams_out_of_range"] / max(1, after["beams_in"])
    check(frac > 0.2, f"map after: {100 * frac:.1f} % of beams beyond the new 3 m limit")
    check(after["occupied_cells"] > 20, f"map after: still a map ({after['occupied_cells']} occupied cells)")
    done = vm.of("done")
    check(len(done) >= 1 and done[0]["scans"] == MAX_SCANS and done[0]["generation"] == 2
          and done[0]["link_nacks"] == 3, f"daemon done: 3 NACKs on the device, generation 2 ({done[:1]})")
    starts = vm.of("start")
    check(len(starts) == 2 and (starts[0]["running_seq"], starts[0]["source"]) == (0, 1)
          and (starts[1]["running_seq"], starts[1]["source"]) == (1, 2),
          "restart comes up on the stored profile (sequence 1, source stored)")
    say(f"VM boot to waiting {boot_s:.1f} s, good push with verify {push_s:.1f} s, whole run {total_s:.1f} s (TCG)")


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(sys.argv[1])
    qemu = shutil.which("qemu-system-x86_64")
    if qemu is None:
        skip("qemu-system-x86_64 is not installed (make deps)")
    if not (out / "vmlinuz").is_file() or not (out / "initramfs-profile.cpio.gz").is_file():
        skip(f"no VM image in {out} (tests/hil/can_vm.sh build-profile could not build one)")
    try:
        import can  # noqa: F401
        import serial  # noqa: F401
    except ImportError as exc:
        skip(f"{exc.name} is not installed in this Python (make deps)")
    try:
        run(out, qemu)
    except Failed as exc:
        say(f"FAILED: {exc}")
        return 1
    say("PASSED")
    return 0


if __name__ == "__main__":
    sys.exit(main())
