"""The umbrella command's manners: --version, a closed pipe, the standalone tools as subcommands."""

from __future__ import annotations

import os
import sys

from rangeslam.cli import main


def test_version(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.startswith("rangeslam ")


def test_a_closed_pipe_is_no_traceback(monkeypatch):
    # `rangeslam profiles | head -0`: the reader has gone before the first line
    r, w = os.pipe()
    os.close(r)
    out = os.fdopen(w, "w", buffering=1)
    monkeypatch.setattr(sys, "stdout", out)
    try:
        assert main(["profiles"]) == 141
    finally:
        monkeypatch.undo()


def test_standalone_tools_are_subcommands_too(capsys):
    for tool in ("tune-profile", "push-profile", "get-profile"):
        try:
            main([tool, "--help"])
        except SystemExit as exc:
            assert exc.code == 0
        assert capsys.readouterr().out.startswith(f"usage: {tool}")
