"""Subcommands of `rangeslam`; every module here with a register(subparsers) is one command."""
