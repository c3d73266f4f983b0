"""Lookups over the generated schema mirror (schema.py): keys by name and id, the front-end names, and
the nearest valid key for a misspelt one. Everything here derives from schema.py, which
rs_profile_tool generates from the C key table; nothing in Python parses config.c."""

from __future__ import annotations

import difflib
import re

from . import schema

BY_NAME: dict[str, schema.Key] = {k.name: k for k in schema.KEYS}
BY_ID: dict[int, schema.Key] = {k.id: k for k in schema.KEYS}


def _algorithms() -> dict[str, int]:
    # The C table documents the enum in the key's doc ("front-end: 0 graph, 1 hector, 2 rbpf"); the
    # generator does not emit it separately, so the names are read from there, the one source.
    pairs = re.findall(r"(\d+)\s+([a-z_]+)", BY_NAME["algorithm"].doc)
    names = {name: int(num) for num, name in pairs}
    if sorted(names.values()) != list(range(int(BY_NAME["algorithm"].max) + 1)):
        raise RuntimeError(f"schema.py: cannot read the front-ends from {BY_NAME['algorithm'].doc!r}")
    return names


#: front-end name -> value of the `algorithm` key
ALGORITHMS: dict[str, int] = _algorithms()


def nearest(name: str, choices: list[str] | None = None) -> str:
    """The valid key closest to name (difflib ratio), for error messages."""
    pool = list(BY_NAME) if choices is None else choices
    best = difflib.get_close_matches(name, pool, n=1, cutoff=0.0)
    return best[0] if best else ""


#: The drivers' spellings before they took the profiles' (drivers/src/proto/sensor.c keeps the same
#: aliases for rs_sensor_find; tests/python/test_drivers_tools.py checks the two agree).
SENSOR_ALIASES: dict[str, str] = {"ydlidar-x4": "ydlidar_x4", "tf03": "tf03_can", "rplidar-express": "rplidar_express"}


def normalise_sensor_name(text: str) -> str:
    """One spelling per sensor, the profiles' (`ydlidar_x4`, `tf03_can`), which the drivers use too;
    the drivers' old spellings (`ydlidar-x4`, `tf03`) are accepted as aliases."""
    name = text.strip()
    return SENSOR_ALIASES.get(name, name.replace("-", "_"))
