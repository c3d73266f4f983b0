"""Profiles for devices: the binary blob of lib/include/rangeslam/rs_profile.h (encode, decode,
validate). The text forms are text.py's.

The binary form is built exactly as the C encoder builds it (same field order, same float32 bits,
same CRC), so a blob made here is the blob the device stores.

Every parameter the profile lists is encoded (all keys with all_keys=True): the device applies a
profile onto its board's default config, so a listed value must travel even when it equals the
library default. Decoding applies a blob onto the library defaults and lists the fields present
that differ from them. Validation mirrors rs_config_validate (bounds in float32, integers for u32 keys,
the cross-field rules) so mistakes are caught before anything is sent; the device checks again.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any

from ..errors import InputError
from . import keys, schema

FORMAT_TAG = "rangeslam-profile/1"
FLAG_ALL_KEYS = 0x0001
TYPE_CODE = {"f32": 0, "u32": 1}
_HEADER = struct.Struct("<IBBHIIHH")  # magic, major, minor, header_bytes, sensor, seq, payload, flags
_KEYS_BY_NAME = keys.BY_NAME
_KEYS_BY_ID = keys.BY_ID


class ProfileError(InputError):
    """A profile that the device would refuse; `code` is the rs_status_t name (RS_ERR_...)."""

    def __init__(self, code: str, message: str, key: str | None = None) -> None:
        super().__init__(message)
        self.code = code
        self.key = key


def f32(value: float) -> float:
    """value rounded to float32, as the device stores it."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def sensor_id(sensor: str | int) -> int:
    """A sensor id from a name in schema.SENSORS or a number."""
    if isinstance(sensor, int) and not isinstance(sensor, bool):
        if not 0 < sensor <= 0xFFFFFFFF:
            raise InputError(f"sensor id {sensor} is outside 1..0xFFFFFFFF")
        return sensor
    text = keys.normalise_sensor_name(str(sensor))
    if text in schema.SENSORS:
        return schema.SENSORS[text]
    try:
        return sensor_id(int(text, 0))
    except ValueError:
        names = ", ".join(sorted(schema.SENSORS))
        raise InputError(f"unknown sensor {sensor!r}; known: {names}") from None


def sensor_name(sid: int) -> str:
    for name, value in schema.SENSORS.items():
        if value == sid:
            return name
    return f"0x{sid:08X}"


def defaults() -> dict[str, float]:
    """Every key at its default, as the device holds it (float32 for f32 keys)."""
    return {k.name: (f32(k.default) if k.type == "f32" else int(k.default)) for k in schema.KEYS}


def check_value(name: str, value: Any) -> float | int:
    """The value as the device will hold it, or ProfileError(RS_ERR_NOT_FOUND / RS_ERR_BAD_CONFIG)."""
    key = _KEYS_BY_NAME.get(name)
    if key is None:
        raise ProfileError("RS_ERR_NOT_FOUND", f"unknown parameter {name!r} (nearest valid key: "
                                               f"{keys.nearest(name)})", name)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProfileError("RS_ERR_BAD_CONFIG", f"{name}: {value!r} is not a number", name)
    held: float | int
    if key.type == "u32":
        if float(value) != int(value):
            raise ProfileError("RS_ERR_BAD_CONFIG", f"{name} takes an integer, not {value!r}", name)
        held = int(value)
    else:
        held = f32(float(value))
    if math.isnan(held) or not key.min <= held <= key.max:
        raise ProfileError("RS_ERR_BAD_CONFIG", f"{name} = {value!r} is outside [{key.min:g}, {key.max:g}]", name)
    return held


def validate_config(cfg: dict[str, float | int]) -> None:
    """The cross-field rules of rs_config_validate."""
    if not cfg["min_range"] < cfg["max_range"]:
        raise ProfileError("RS_ERR_BAD_CONFIG",
                           f"min_range {cfg['min_range']:g} must be below max_range {cfg['max_range']:g}",
                           "min_range")
    if cfg["submaps.max_cells_side"] * cfg["submaps.resolution"] < 2.0:
        raise ProfileError("RS_ERR_BAD_CONFIG",
                           "submaps.max_cells_side x submaps.resolution must be at least 2 m",
                           "submaps.max_cells_side")


@dataclass
class Profile:
    sensor_id: int
    params: dict[str, float | int] = field(default_factory=dict)
    seq: int | None = None
    flags: int = 0

    def config(self) -> dict[str, float | int]:
        """Every key: the defaults with this profile's values applied, validated."""
        cfg = defaults()
        for name, value in self.params.items():
            cfg[name] = check_value(name, value)
        validate_config(cfg)
        return cfg


def _bits(key: schema.Key, value: float) -> int:
    if key.type == "f32":
        return struct.unpack("<I", struct.pack("<f", float(value)))[0]
    return int(value) & 0xFFFFFFFF


def encode(profile: Profile, seq: int | None = None, all_keys: bool = False) -> bytes:
    """The binary blob, byte for byte what rs_profile_encode writes."""
    s = profile.seq if seq is None else seq
    if s is None:
        raise InputError("the profile has no sequence number (give one, or let push-profile pick it)")
    if not 0 <= s <= 0xFFFFFFFF:
        raise InputError(f"sequence {s} is outside 0..0xFFFFFFFF")
    cfg = profile.config()
    payload = bytearray()
    for key in schema.KEYS:  # ascending id, like the C table
        bits = _bits(key, cfg[key.name])
        if not all_keys and key.name not in profile.params:
            continue
        payload += struct.pack("<HBBI", key.id, TYPE_CODE[key.type], 4, bits)
    flags = FLAG_ALL_KEYS if all_keys else 0
    head = _HEADER.pack(schema.PROFILE_MAGIC, schema.VERSION_MAJOR, schema.VERSION_MINOR, schema.HEADER_BYTES,
                        profile.sensor_id, s, len(payload), flags)
    body = head + bytes(payload)
    blob = body + struct.pack("<I", zlib.crc32(body))
    if len(blob) > schema.MAX_BYTES:
        raise ProfileError("RS_ERR_CAPACITY", f"profile of {len(blob)} bytes exceeds {schema.MAX_BYTES}")
    return blob


def decode(blob: bytes, expected_sensor: int | None = None) -> Profile:
    """Checks and decodes a blob as rs_profile_apply does; params holds the keys off default."""
    if len(blob) < 8:
        raise ProfileError("RS_ERR_TRUNCATED", f"{len(blob)} bytes is shorter than a profile header")
    magic, major, minor, hdr_bytes = struct.unpack_from("<IBBH", blob)
    if magic != schema.PROFILE_MAGIC:
        raise ProfileError("RS_ERR_PARSE", f"not a profile (magic 0x{magic:08X})")
    if major != schema.VERSION_MAJOR:
        raise ProfileError("RS_ERR_VERSION", f"format version {major}.{minor} is not readable here "
                                             f"(this build reads {schema.VERSION_MAJOR}.x)")
    if hdr_bytes < schema.HEADER_BYTES:
        raise ProfileError("RS_ERR_PARSE", f"header of {hdr_bytes} bytes is too short")
    if len(blob) < schema.HEADER_BYTES:
        raise ProfileError("RS_ERR_TRUNCATED", "profile ends inside its header")
    _, _, _, _, sid, seq, payload_bytes, flags = _HEADER.unpack_from(blob)
    total = hdr_bytes + payload_bytes + 4
    if len(blob) < total:
        raise ProfileError("RS_ERR_TRUNCATED", f"profile declares {total} bytes, {len(blob)} present")
    (crc,) = struct.unpack_from("<I", blob, total - 4)
    if zlib.crc32(blob[: total - 4]) != crc:
        raise ProfileError("RS_ERR_CRC", "CRC-32 mismatch: the profile is corrupted")
    if expected_sensor is not None and sid != expected_sensor:
        raise ProfileError("RS_ERR_WRONG_SENSOR", f"profile is for sensor {sensor_name(sid)}, "
                                                  f"not {sensor_name(expected_sensor)}")
    cfg = defaults()
    seen: set[int] = set()
    pos, end = hdr_bytes, hdr_bytes + payload_bytes
    while pos < end:
        if end - pos < 4:
            raise ProfileError("RS_ERR_PARSE", "a field header runs past the payload")
        tag, typ, vlen = struct.unpack_from("<HBB", blob, pos)
        pos += 4
        if end - pos < vlen:
            raise ProfileError("RS_ERR_PARSE", f"field {tag} runs past the payload")
        key = _KEYS_BY_ID.get(tag)
        if key is None:
            pos += vlen  # a key from a newer schema
            continue
        if tag in seen or typ != TYPE_CODE[key.type] or vlen != 4:
            raise ProfileError("RS_ERR_PARSE", f"field {key.name} is repeated or mistyped", key.name)
        seen.add(tag)
        raw = blob[pos: pos + 4]
        pos += 4
        value = struct.unpack("<f", raw)[0] if key.type == "f32" else struct.unpack("<I", raw)[0]
        cfg[key.name] = check_value(key.name, value)
    validate_config(cfg)
    dflt = defaults()
    params = {n: v for n, v in cfg.items() if _bits(_KEYS_BY_NAME[n], v) != _bits(_KEYS_BY_NAME[n], dflt[n])}
    return Profile(sensor_id=sid, params=params, seq=seq, flags=flags)


def mismatches(params: dict[str, Any], device: Profile) -> list[str]:
    """The parameters whose value on the device (its decoded profile over the defaults) is not the
    value asked for, rounded as the device holds it; one 'key = held (wanted w)' line each."""
    held = device.config()
    out = []
    for name, value in params.items():
        want = check_value(name, value)
        if name not in held or _bits(_KEYS_BY_NAME[name], held[name]) != _bits(_KEYS_BY_NAME[name], want):
            out.append(f"{name} = {held.get(name)!r} (wanted {want!r})")
    return out

