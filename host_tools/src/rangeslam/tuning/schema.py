"""The core's parameter schema as seen from Python.

lib/src/config.c holds the one key table. `python -m rangeslam.tuning.schema --write` parses it into
the generated module _schema_keys.py (shipped, so an installed package needs no C sources); a test
keeps the two equal.
"""

from __future__ import annotations

import argparse
import ast
import operator
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError


@dataclass(frozen=True)
class SchemaKey:
    """One parameter of the core: type 'real' (F32) or 'int' (U32), inclusive bounds, default."""

    id: int
    name: str
    type: str
    low: float
    high: float
    default: float
    doc: str


_ENTRY = re.compile(
    r'\b(F32|U32)\(\s*(\d+)\s*,\s*"([^"]+)"\s*,\s*([\w.]+)\s*,\s*([^,]+?)\s*,\s*([^,]+?)\s*,'
    r'\s*([^,]+?)\s*,\s*"((?:[^"\\]|\\.)*)"\s*\)')

_BINOPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
           ast.Div: operator.truediv, ast.LShift: operator.lshift}


def _c_number(expr: str) -> float:
    """Evaluates the constant C expressions the table uses (literals, DEG(x), <<, arithmetic)."""
    text = re.sub(r"\bDEG\(([^()]*)\)", r"((\1) * 3.14159265358979323846 / 180.0)", expr)
    text = re.sub(r"\bRS_PI\b", "3.14159265358979323846", text)
    text = re.sub(r"(?<=[0-9])[uUlLfF]+\b", "", text)

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return node.value
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
            return -ev(node.operand)
        if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
            return _BINOPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(f"unsupported constant expression in the key table: {expr!r}")

    return float(ev(ast.parse(text, mode="eval")))


def parse_config_c(path: Path) -> list[SchemaKey]:
    """Reads the rs_config_keys table from config.c; raises InputError when it holds no entry."""
    text = path.read_text(encoding="utf-8")
    start = text.find("k_keys[]")
    body = text[start:text.find("};", start)] if start >= 0 else ""
    keys = [SchemaKey(int(m[2]), m[3], "real" if m[1] == "F32" else "int", _c_number(m[5]),
                      _c_number(m[6]), _c_number(m[7]), m[8]) for m in _ENTRY.finditer(body)]
    if not keys:
        raise InputError(f"{path}: no key table (k_keys[]) found")
    return keys


_CACHE: dict[str, SchemaKey] | None = None


def load_keys() -> dict[str, SchemaKey]:
    """The schema by name: parsed from lib/src/config.c in a source checkout (so a key added there is
    known at once), else from the generated mirror shipped with the package."""
    global _CACHE
    if _CACHE is None:
        config_c = Path(__file__).resolve().parents[4] / "lib" / "src" / "config.c"
        try:
            keys = parse_config_c(config_c)
        except (OSError, InputError, ValueError):
            from . import _schema_keys

            keys = [SchemaKey(*k) for k in _schema_keys.KEYS]
        _CACHE = {k.name: k for k in keys}
    return _CACHE


def render_module(keys: list[SchemaKey], source: str) -> str:
    lines = [f'"""Generated from {source} by `python -m rangeslam.tuning.schema --write`; do not edit."""',
             "", "# (id, name, type, low, high, default, doc)", "KEYS = ["]
    for k in keys:
        lines.append(f"    ({k.id}, {k.name!r}, {k.type!r}, {k.low!r}, {k.high!r}, {k.default!r}, {k.doc!r}),")
    lines.append("]")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    root = Path(__file__).resolve().parents[4]
    parser = argparse.ArgumentParser(description="Mirror the core's key table into _schema_keys.py.")
    parser.add_argument("--config-c", type=Path, default=root / "lib" / "src" / "config.c")
    parser.add_argument("--write", action="store_true", help="write the module (default: check it)")
    args = parser.parse_args(argv)
    target = Path(__file__).with_name("_schema_keys.py")
    text = render_module(parse_config_c(args.config_c), "lib/src/config.c")
    if args.write:
        if not target.exists() or target.read_text(encoding="utf-8") != text:
            target.write_text(text, encoding="utf-8")
            print(f"wrote {target}")
        return 0
    if not target.exists() or target.read_text(encoding="utf-8") != text:
        print(f"{target} is stale: run `make tuner-schema`", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

