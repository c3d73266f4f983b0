#!/usr/bin/env python3
"""Turns boards/<name>/board.toml into the build's view of a board: a C header (rs_board.h) with
the sensor, ports, memory budget and default profile, and a make fragment (board.mk) with the
toolchain. Boards are data; this is the only code that reads them at build time."""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path

KINDS = ("linux", "mcu")


def fail(msg: str) -> None:
    print(f"board_header: {msg}", file=sys.stderr)
    sys.exit(1)


def c_str(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def load(path: Path) -> dict:
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except FileNotFoundError:
        fail(f"{path} does not exist (boards are boards/<name>/board.toml)")
    except tomllib.TOMLDecodeError as exc:
        fail(f"{path}: {exc}")
    return {}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("board_toml", type=Path)
    ap.add_argument("--header", type=Path, required=True)
    ap.add_argument("--mk", type=Path, required=True)
    args = ap.parse_args()
    b = load(args.board_toml)
    for section in ("board", "toolchain", "memory", "sensor", "control", "storage"):
        if section not in b:
            fail(f"{args.board_toml}: missing [{section}]")
    name = b["board"].get("name") or fail("[board] name is required")
    kind = b["board"].get("kind", "linux")
    if kind not in KINDS:
        fail(f"[board] kind must be one of {KINDS}, not {kind!r}")
    mem = b["memory"]
    for k in ("flash_bytes", "ram_bytes", "arena_bytes"):
        if not isinstance(mem.get(k), int) or mem[k] < 0:
            fail(f"[memory] {k} must be a non-negative integer")
    sensor = str(b["sensor"].get("id", ""))
    if not sensor.isidentifier():
        fail("[sensor] id must be a sensor name such as 'ld06' (rs_profile.h RS_SENSOR_*)")
    profile = b.get("profile", {})
    for key, value in profile.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            fail(f"[profile] {key} must be a number")

    guard = "RS_BOARD_H"
    lines = [
        f"/* Generated from {args.board_toml} by mk/board_header.py: edit the board file, not this. */",
        f"#ifndef {guard}",
        f"#define {guard}",
        f"#define RS_BOARD_NAME {c_str(name)}",
        f"#define RS_BOARD_KIND_{kind.upper()} 1",
        f"#define RS_BOARD_SENSOR_ID RS_SENSOR_{sensor.upper()}",
        f"#define RS_BOARD_SENSOR_NAME {c_str(sensor)}",
        f"#define RS_BOARD_SENSOR_URL {c_str(str(b['sensor'].get('url', '')))}",
        f"#define RS_BOARD_SENSOR_PROTOCOL {c_str(str(b['sensor'].get('protocol', sensor)))}",
        f"#define RS_BOARD_CONTROL_URL {c_str(str(b['control'].get('url', '')))}",
        f"#define RS_BOARD_STORE_URL {c_str(str(b['storage'].get('url', '')))}",
        f"#define RS_BOARD_STORE_BLOCK_BYTES {int(b['storage'].get('block_bytes', 4096))}u",
        f"#define RS_BOARD_FLASH_BYTES {mem['flash_bytes']}u",
        f"#define RS_BOARD_RAM_BYTES {mem['ram_bytes']}u",
        f"#define RS_BOARD_ARENA_BYTES {mem['arena_bytes']}u",
        f"#define RS_BOARD_DEFAULT_PROFILE_COUNT {len(profile)}u",
        "/* The board's default profile: rs_config_set(name, value) on top of rs_config_default(). */",
        "#define RS_BOARD_DEFAULT_PROFILE { \\",
    ]
    for key, value in profile.items():
        lines.append(f"    {{{c_str(key)}, {float(value)!r}}}, \\")
    lines += ["    {0, 0.0} }", f"#endif /* {guard} */", ""]
    args.header.parent.mkdir(parents=True, exist_ok=True)
    args.header.write_text("\n".join(lines))

    tc = b["toolchain"]
    mk = [
        f"# Generated from {args.board_toml} by mk/board_header.py.",
        f"BOARD_NAME := {name}",
        f"BOARD_KIND := {kind}",
        f"BOARD_CC := {tc.get('cc', 'gcc')}",
        f"BOARD_SIZE := {tc.get('size', 'size')}",
        f"BOARD_CFLAGS := {' '.join(tc.get('cflags', []))}",
        f"BOARD_LDFLAGS := {' '.join(tc.get('ldflags', []))}",
        f"BOARD_LDSCRIPT := {tc.get('linker_script', '')}",
        f"BOARD_APT := {' '.join(tc.get('apt', []))}",
        f"BOARD_FLASH_BYTES := {mem['flash_bytes']}",
        f"BOARD_RAM_BYTES := {mem['ram_bytes']}",
        f"BOARD_ARENA_BYTES := {mem['arena_bytes']}",
        "",
    ]
    args.mk.write_text("\n".join(mk))
    return 0


if __name__ == "__main__":
    sys.exit(main())
