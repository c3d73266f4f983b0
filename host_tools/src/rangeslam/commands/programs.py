"""`rangeslam programs`: where each native program the tools run is found, and by which rule."""

from __future__ import annotations

import argparse
import json

from ..errors import NativeError
from ..native import PROGRAMS, locate

EPILOG = """examples:
  rangeslam programs                  one line per program: name, path, rule
  rangeslam programs --json

Search order, first match wins (docs/install.md):
  RANGESLAM_BIN_DIR   when set, the only place looked in (an explicit override)
  PATH                e.g. `make install PREFIX=P` with P/bin on PATH
  RANGESLAM_PREFIX    P/bin of an install that is not on PATH
  wheel               the programs bundled in the installed wheel (make wheel)
  environment         the bin directory of this Python environment
  checkout            build/bin of the checkout an editable install comes from (make build)
Exit status 1 when a program is missing (its line says where it was looked for).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("programs", help="show where the native programs (rs_run, ceres_align, ...) are found",
                       description="Locate every native program the host tools run, by the documented "
                                   "search order.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--json", action="store_true", help="print {name: {path, rule} or {error}} as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    table: dict[str, dict[str, str]] = {}
    for name in PROGRAMS:
        try:
            found = locate(name)
            table[name] = {"path": str(found.path), "rule": found.rule}
        except NativeError as exc:
            table[name] = {"error": str(exc)}
    if args.json:
        print(json.dumps(table, indent=2))
    else:
        for name, row in table.items():
            print(f"{name:16s} {row['path']}  ({row['rule']})" if "path" in row else f"{name:16s} {row['error']}")
    return 1 if any("error" in row for row in table.values()) else 0
