"""`rangeslam`: the umbrella command. Each subcommand lives in rangeslam.commands.<name> and
exposes register(subparsers); they are discovered, so adding a command touches no other file."""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from importlib import metadata

from . import commands
from .commands import profile_tools
from .errors import RangeslamError

EPILOG = """examples:
  rangeslam run --log intel.log.gz --map-out out/intel.pgm --traj-out out/intel.txt
  rangeslam eval-traj --traj out/intel.txt --ref intel.log.gz
  rangeslam <command> --help      details and examples for one command
"""


def _version() -> str:
    try:
        return metadata.version("rangeslam")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rangeslam",
        description="2D SLAM for iToF cameras and LiDARs: run the core, simulate, evaluate, tune.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"rangeslam {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        register = getattr(module, "register", None)
        if register is not None:
            register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in profile_tools.TOOLS:  # the standalone tools parse their own options
        return profile_tools.run_tool(argv[0], argv[1:])
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except RangeslamError as exc:
        print(f"rangeslam {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except BrokenPipeError:
        # the reader (`| head`) has gone: say nothing more, and keep Python from a second error at exit
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141


if __name__ == "__main__":
    sys.exit(main())
