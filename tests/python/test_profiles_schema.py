"""The Python mirror of the parameter schema equals the C key table; boards' profiles are valid."""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

import pytest
from _profiles_helpers import tool, tool_json
from rangeslam.profiles import format as pformat
from rangeslam.profiles import schema

ROOT = Path(__file__).resolve().parents[2]


def c_schema() -> list[dict]:
    return [json.loads(line) for line in tool("schema").stdout.splitlines()]


def test_python_key_table_equals_the_c_table() -> None:
    rows = c_schema()
    c_keys = [r["key"] for r in rows if "key" in r]
    assert len(c_keys) == len(schema.KEYS), "run `make profiles-schema` after changing lib/src/config.c"
    for c, py in zip(c_keys, schema.KEYS):
        assert (c["id"], c["name"], c["type"]) == (py.id, py.name, py.type)
        assert (c["min"], c["max"], c["default"]) == (py.min, py.max, py.default), py.name
    c_sensors = {r["sensor"]["name"]: r["sensor"]["id"] for r in rows if "sensor" in r}
    assert c_sensors == schema.SENSORS
    fmt = rows[0]["format"]
    assert (fmt["magic"], fmt["major"], fmt["minor"], fmt["header_bytes"], fmt["max_bytes"]) == (
        schema.PROFILE_MAGIC, schema.VERSION_MAJOR, schema.VERSION_MINOR, schema.HEADER_BYTES, schema.MAX_BYTES)


def test_generated_mirror_is_up_to_date() -> None:
    generated = tool("schema", "--python").stdout
    on_disk = (ROOT / "host_tools/src/rangeslam/profiles/schema.py").read_text()
    assert generated == on_disk, "host_tools/src/rangeslam/profiles/schema.py is stale: run `make profiles-schema`"


@pytest.mark.parametrize("board", sorted(p.parent.name for p in (ROOT / "boards").glob("*/board.toml")))
def test_board_default_profile_is_valid_and_fits_the_arena(board: str) -> None:
    data = tomllib.loads((ROOT / "boards" / board / "board.toml").read_text())
    params = data.get("profile", {})
    prof = pformat.Profile(pformat.sensor_id(data["sensor"]["id"]), dict(params), seq=0)
    prof.config()  # raises on an unknown key or a bad value
    res = tool_json("mem", *(f"{k}={v}" for k, v in params.items()))
    assert res["valid"], res
    arena = data["memory"]["arena_bytes"]
    print(f"board {board}: default profile needs {res['mem_required']} B of arena, board gives {arena} B")
    assert 0 < res["mem_required"] <= arena


def test_apartment_profile_with_loop_closure_fits_in_one_mebibyte() -> None:
    data = tomllib.loads((ROOT / "boards/stm32h7b3/board.toml").read_text())
    params = data["profile"]
    cfg = pformat.Profile(schema.SENSORS["ld06"], dict(params), seq=0).config()
    side_m = cfg["submaps.max_cells_side"] * cfg["submaps.resolution"]
    assert cfg["submaps.resolution"] == pytest.approx(0.05)
    assert cfg["optimize_every_n_nodes"] > 0 and cfg["constraint_builder.min_score"] < 1.0  # loop closure on
    assert cfg["algorithm"] == 0
    res = tool_json("mem", *(f"{k}={v}" for k, v in params.items()))
    print(f"apartment profile: rs_slam_mem_required = {res['mem_required']} B "
          f"(submap {side_m:.1f} m square, {cfg['capacity.max_nodes']} nodes)")
    assert res["mem_required"] <= 1 << 20
