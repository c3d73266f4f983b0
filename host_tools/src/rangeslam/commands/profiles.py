"""`rangeslam profiles`: the profiles and search spaces shipped with the package, by name."""

from __future__ import annotations

import argparse

from ..profiles import text
from ..tuning.space import SPACES_DIR

EPILOG = """examples:
  rangeslam profiles
  rangeslam run --log out/itof/log.carmen --profile itof-80deg --map-out out/itof/map.pgm
  push-profile --link serial:///dev/ttyUSB0 itof-80deg
  tune-profile --space paper5 --data D.yaml --budget 60 --out tuned.yaml

A name works wherever a profile file does (run --profile, push-profile, a data file's base_profile)
and wherever a space file does (tune-profile --space).
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("profiles", help="list the shipped parameter profiles and search spaces",
                       description="List the parameter profiles and tuning search spaces shipped with rangeslam.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    profiles = text.shipped()
    width = max((len(n) for n in profiles), default=8)
    print("profiles (--profile NAME):")
    for name, path in profiles.items():
        prof = text.read_profile(path)
        print(f"  {name:<{width}}  sensor {prof.sensor or '-'}, {len(prof.params)} parameters: {text.describe(path)}")
    spaces = sorted(SPACES_DIR.glob("*.yaml"))
    width = max((len(p.stem) for p in spaces), default=8)
    print("search spaces (tune-profile --space NAME):")
    for path in spaces:
        print(f"  {path.stem:<{width}}  {text.describe(path)}")
    return 0
