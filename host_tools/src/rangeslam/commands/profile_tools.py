"""`rangeslam tune-profile`, `rangeslam push-profile`, `rangeslam get-profile`: the standalone tools
as subcommands too, with the same arguments (`rangeslam tune-profile --help`)."""

from __future__ import annotations

import argparse
from typing import Callable

TOOLS = {
    "tune-profile": ("tune a sensor profile against ground truth (Bayesian optimisation)",
                     "rangeslam.tuning.cli", "main"),
    "push-profile": ("send a parameter profile to a device (serial, CAN, USB)", "rangeslam.profiles.push",
                     "main_push"),
    "get-profile": ("read the profile a device runs", "rangeslam.profiles.push", "main_get"),
}


def run_tool(name: str, argv: list[str]) -> int:
    """Runs the standalone tool `name` with argv (its own parser, --help included)."""
    import importlib

    _, module, func = TOOLS[name]
    return int(getattr(importlib.import_module(module), func)(argv) or 0)


def _forward(name: str) -> Callable[[argparse.Namespace], int]:
    return lambda args: run_tool(name, list(args.tool_args))


def register(sub: argparse._SubParsersAction) -> None:
    for name, (help_text, _module, _func) in TOOLS.items():
        p = sub.add_parser(name, help=help_text, add_help=False,
                           description=f"Same as the `{name}` command; `rangeslam {name} --help` shows its options.")
        p.add_argument("tool_args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
        p.set_defaults(func=_forward(name))
