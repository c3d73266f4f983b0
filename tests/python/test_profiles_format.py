"""The Python profile codec and the C one agree byte for byte and refuse the same inputs."""

from __future__ import annotations

import random
import struct
import zlib
from pathlib import Path

import pytest
from _profiles_helpers import tool, tool_json
from rangeslam.errors import InputError
from rangeslam.profiles import format as pformat
from rangeslam.profiles import schema
from rangeslam.profiles import text as ptext

LD06 = schema.SENSORS["ld06"]


def random_params(rng: random.Random, n: int) -> dict[str, float | int]:
    """n parameters with values off their defaults and inside bounds (cross-field rules kept)."""
    out: dict[str, float | int] = {}
    keys = [k for k in schema.KEYS if k.name not in ("min_range", "max_range", "submaps.max_cells_side",
                                                     "submaps.resolution")]
    for k in rng.sample(keys, n):
        while True:
            if k.type == "u32":
                hi = min(k.max, k.min + 5000)
                v: float | int = rng.randint(int(k.min), int(hi))
            else:
                hi = min(k.max, k.min + 100.0)
                v = pformat.f32(rng.uniform(k.min, hi))
            if v != pformat.defaults()[k.name] and k.min <= v <= k.max:
                out[k.name] = v
                break
    return out


def c_encode(sensor: str, seq: int, params: dict[str, float | int]) -> bytes:
    args = [f"{k}={v:.9g}" if isinstance(v, float) else f"{k}={v}" for k, v in params.items()]
    return bytes.fromhex(tool("encode", "--sensor", sensor, "--seq", str(seq), *args).stdout.strip())


@pytest.mark.parametrize("seed", range(6))
def test_python_and_c_encoders_write_the_same_bytes(seed: int) -> None:
    rng = random.Random(seed)
    params = random_params(rng, rng.randint(1, 12))
    seq = rng.randint(0, 0xFFFFFFFF)
    py = pformat.encode(pformat.Profile(LD06, params, seq))
    assert py == c_encode("ld06", seq, params)
    back = tool_json("decode", "--sensor", "ld06", py.hex())
    assert back["ok"] and back["seq"] == seq and back["fields_applied"] == len(params)
    assert set(back["params"]) == set(params)
    for k, v in params.items():
        assert back["params"][k] == pytest.approx(v, rel=1e-7)
    assert pformat.decode(py, expected_sensor=LD06).params == pytest.approx(params)


def test_all_keys_profile_matches_c_size_and_decodes_to_defaults() -> None:
    blob = pformat.encode(pformat.Profile(LD06, {}, 1), all_keys=True)
    assert len(blob) == schema.HEADER_BYTES + 8 * len(schema.KEYS) + 4
    c_all = bytes.fromhex(tool("encode", "--sensor", "ld06", "--seq", "1", "--all").stdout.strip())
    assert blob == c_all
    assert pformat.decode(blob).params == {}


def _recrc(blob: bytearray) -> bytes:
    struct.pack_into("<I", blob, len(blob) - 4, zlib.crc32(bytes(blob[:-4])))
    return bytes(blob)


def refusal_cases() -> list[tuple[str, bytes, str]]:
    good = pformat.encode(pformat.Profile(LD06, {"max_range": 8.0, "submaps.num_range_data": 50}, 4))
    flipped = bytearray(good)
    flipped[25] ^= 0x10
    major = bytearray(good)
    major[4] = 2
    oob = bytearray(good)
    struct.pack_into("<f", oob, 24, 500.0)  # max_range beyond 200 m
    cross = bytearray(pformat.encode(pformat.Profile(LD06, {"max_range": 8.0}, 1)))
    struct.pack_into("<HBBf", cross, 20, 10, 0, 4, 40.0)  # min_range 40 above the default max_range 30
    return [
        ("bit flip", bytes(flipped), "RS_ERR_CRC"),
        ("truncated", good[:-3], "RS_ERR_TRUNCATED"),
        ("major version 2", _recrc(major), "RS_ERR_VERSION"),
        ("value out of bounds", _recrc(oob), "RS_ERR_BAD_CONFIG"),
        ("cross-field rule", _recrc(cross), "RS_ERR_BAD_CONFIG"),
        ("not a profile", b"\x00" * 30, "RS_ERR_PARSE"),
    ]


@pytest.mark.parametrize("name,blob,code", refusal_cases(), ids=[c[0] for c in refusal_cases()])
def test_both_decoders_refuse_with_the_same_error(name: str, blob: bytes, code: str) -> None:
    with pytest.raises(pformat.ProfileError) as exc:
        pformat.decode(blob, expected_sensor=LD06)
    assert exc.value.code == code
    res = tool_json("decode", "--sensor", "ld06", blob.hex())
    assert not res["ok"] and res["error"] == code


def test_wrong_sensor_is_refused_by_both() -> None:
    blob = pformat.encode(pformat.Profile(schema.SENSORS["rplidar_a1"], {"max_range": 8.0}, 1))
    with pytest.raises(pformat.ProfileError) as exc:
        pformat.decode(blob, expected_sensor=LD06)
    assert exc.value.code == "RS_ERR_WRONG_SENSOR"
    assert tool_json("decode", "--sensor", "ld06", blob.hex())["error"] == "RS_ERR_WRONG_SENSOR"


def test_host_validation_names_the_bad_parameter() -> None:
    with pytest.raises(pformat.ProfileError, match="constraint_builder.min_score") as exc:
        pformat.encode(pformat.Profile(LD06, {"constraint_builder.min_score": 1.5}, 1))
    assert exc.value.code == "RS_ERR_BAD_CONFIG"
    with pytest.raises(pformat.ProfileError, match="integer"):
        pformat.Profile(LD06, {"submaps.num_range_data": 12.5}, 1).config()
    with pytest.raises(pformat.ProfileError, match="unknown parameter"):
        pformat.Profile(LD06, {"no.such.key": 1}, 1).config()
    with pytest.raises(pformat.ProfileError, match="min_range"):
        pformat.Profile(LD06, {"min_range": 9.0, "max_range": 8.0}, 1).config()


def test_yaml_round_trip_and_clear_errors(tmp_path: Path) -> None:
    prof = pformat.Profile(LD06, {"max_range": 8.0, "submaps.num_range_data": 50}, 9)
    path = tmp_path / "p.yaml"
    ptext.write_profile(path, ptext.from_device(prof))
    back = ptext.read_profile(path).device_profile()
    assert (back.sensor_id, back.seq, back.params) == (LD06, 9, prof.params)
    assert pformat.encode(back) == pformat.encode(prof)
    (tmp_path / "bad.yaml").write_text("sensor: ld06\nparams: [1, 2]\n")
    with pytest.raises(InputError, match="params"):
        ptext.read_profile(tmp_path / "bad.yaml")
    (tmp_path / "nosensor.yaml").write_text("params: {max_range: 3}\n")
    with pytest.raises(InputError, match="sensor"):
        ptext.read_profile(tmp_path / "nosensor.yaml").device_profile()
    with pytest.raises(InputError, match="unknown sensor"):
        pformat.sensor_id("lidar9000")
    assert pformat.sensor_id("ydlidar-x4") == schema.SENSORS["ydlidar_x4"]  # the drivers' spelling
    with pytest.raises(InputError, match="not found"):
        ptext.read_profile(tmp_path / "missing.yaml")
