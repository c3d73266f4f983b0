"""Shared helpers of the driver commands (record, decode, emulate): sensor names and running the
native drivers programs with clear errors."""

from __future__ import annotations

import subprocess

from ..errors import InputError, NativeError
from ..native import binary
from ..profiles.keys import SENSOR_ALIASES

#: the driver parsers (rs_sensors in drivers/src/proto/sensor.c); a model's name is its profile sensor name
SENSORS = ("ld06", "rplidar", "rplidar_express", "ydlidar_x4", "itof", "tf03_can", "canscan")


def sensor_arg(text: str) -> str:
    """argparse type of --sensor: the old spellings (`ydlidar-x4`, `tf03`) become today's."""
    return SENSOR_ALIASES.get(text, text)


def run_driver_tool(name: str, args: list[str], *, timeout: float | None = None) -> subprocess.CompletedProcess[str]:
    """Runs build/bin/<name>; a usage error (exit 2) becomes InputError, any other failure NativeError."""
    proc = subprocess.run([str(binary(name)), *args], capture_output=True, text=True, timeout=timeout, check=False)
    if proc.returncode == 2:
        raise InputError((proc.stderr or proc.stdout).strip())
    if proc.returncode != 0:
        raise NativeError(f"{name} failed (exit {proc.returncode}): {(proc.stderr or proc.stdout).strip()}")
    return proc
