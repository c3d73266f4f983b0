"""The health ledger: every benchmark run with both an ATE and a health verdict, one JSON line each.

`make bench` names the ledger in $RANGESLAM_HEALTH_LEDGER ($(BUILD)/bench/health-ledger.jsonl) and
empties it before the first benchmark; each benchmark calls `record(...)` where it has both figures
(without the variable, `record` does nothing). The last target, `make bench-health`, runs this
module: the confusion table of ATE class (<= 0.10 m, 0.10-0.50 m, > 0.50 m) against the verdict
(ok, suspect, broken), every run that breaks the rule of issue 17 (above 0.50 m and "ok", or at most
0.10 m and not "ok"), and the same as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

ENV = "RANGESLAM_HEALTH_LEDGER"
VERDICTS = ("ok", "suspect", "broken")
GOOD_M = 0.10  # at most this ATE: the verdict must be ok
BAD_M = 0.50   # above this ATE: the verdict must not be ok
CLASSES = ("<= 0.10 m", "0.10-0.50 m", "> 0.50 m")
FLAG_NAMES = {1: "low-score", 2: "odometry", 4: "strained-loops", 8: "disputed-loops", 16: "particles", 32: "unchecked"}


@dataclass(frozen=True)
class Entry:
    """One run: which benchmark, on what, with which front-end and settings, its ATE and verdict."""

    benchmark: str
    case: str
    algorithm: str
    params: str
    ate_m: float
    health: str
    health_flags: int


def ledger_path() -> Path | None:
    value = os.environ.get(ENV, "").strip()
    return Path(value) if value else None


def flag_names(flags: int) -> list[str]:
    return [name for bit, name in FLAG_NAMES.items() if flags & bit]


def params_tag(params: Mapping[str, float] | None, base: str = "") -> str:
    """A short, stable name of a run's settings: `base` (a profile's name) plus the keys changed."""
    parts = [base] if base else []
    parts += [f"{k}={v:g}" for k, v in sorted((params or {}).items())]
    return " ".join(parts) if parts else "defaults"


def record(benchmark: str, case: str, algorithm: str, params: str, ate_m: float | None,
           figures: Mapping[str, Any] | None = None, *, health: str | None = None,
           health_flags: int | None = None, path: Path | None = None) -> Entry | None:
    """Appends one run to the ledger and returns it; None (nothing written) without a ledger, an
    ATE or a verdict. The verdict comes from `figures` (rs_run's JSON: "health", "health_flags")
    unless given as `health` / `health_flags`."""
    path = path or ledger_path()
    if figures is not None:
        health = health if health is not None else figures.get("health")  # type: ignore[assignment]
        health_flags = health_flags if health_flags is not None else figures.get("health_flags")  # type: ignore[assignment]
    if path is None or ate_m is None or health is None:
        return None
    if health not in VERDICTS:
        raise ValueError(f"unknown health verdict {health!r}")
    entry = Entry(benchmark, case, algorithm, params, float(ate_m), str(health), int(health_flags or 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as f:
        f.write(json.dumps({**asdict(entry), "health_flag_names": flag_names(entry.health_flags)}) + "\n")
    return entry


def read(path: Path) -> list[Entry]:
    entries = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            d = json.loads(line)
            entries.append(Entry(d["benchmark"], d["case"], d["algorithm"], d["params"], float(d["ate_m"]),
                                 d["health"], int(d["health_flags"])))
    return entries


def ate_class(ate_m: float) -> str:
    return CLASSES[0] if ate_m <= GOOD_M else CLASSES[1] if ate_m <= BAD_M else CLASSES[2]


def violates(e: Entry) -> bool:
    """Above 0.50 m but ok, or at most 0.10 m but flagged."""
    return (e.ate_m > BAD_M and e.health == "ok") or (e.ate_m <= GOOD_M and e.health != "ok")


def confusion(entries: Iterable[Entry]) -> dict[str, Any]:
    """The table {class: {verdict: count}}, the violations, and the runs without a finite ATE."""
    runs = list(entries)
    finite = [e for e in runs if math.isfinite(e.ate_m)]
    table = {c: {v: 0 for v in VERDICTS} for c in CLASSES}
    for e in finite:
        table[ate_class(e.ate_m)][e.health] += 1
    per_benchmark: dict[str, int] = {}
    for e in runs:
        per_benchmark[e.benchmark] = per_benchmark.get(e.benchmark, 0) + 1
    return {"runs": len(runs), "per_benchmark": per_benchmark, "table": table,
            "violations": [asdict(e) for e in finite if violates(e)],
            "no_finite_ate": [asdict(e) for e in runs if not math.isfinite(e.ate_m)]}


def format_table(c: Mapping[str, Any]) -> str:
    lines = [f"health verdict against ATE over {c['runs']} runs ("
             + ", ".join(f"{b} {n}" for b, n in sorted(c["per_benchmark"].items())) + ")",
             f"{'ATE':14} {'runs':>5} " + " ".join(f"{v:>8}" for v in VERDICTS)]
    for cls, row in c["table"].items():
        lines.append(f"{cls:14} {sum(row.values()):5d} " + " ".join(f"{row[v]:8d}" for v in VERDICTS))
    v = c["violations"]
    lines.append(f"rule (above {BAD_M:.2f} m flagged, at most {GOOD_M:.2f} m ok): "
                 + ("kept by every run" if not v else f"{len(v)} run(s) break it:"))
    for e in v:
        flags = ",".join(flag_names(e["health_flags"])) or "-"
        lines.append(f"  {e['benchmark']:16} {e['case']:28} {e['algorithm']:7} {e['params'][:48]:48} "
                     f"ATE {e['ate_m']:7.3f} m  {e['health']} ({flags})")
    for e in c["no_finite_ate"]:
        lines.append(f"  no finite ATE: {e['benchmark']} {e['case']} {e['algorithm']} {e['params']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.ledger", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ledger", type=Path, help=f"the ledger (default ${ENV})")
    parser.add_argument("--json", type=Path, help="write the table and the violations as JSON")
    parser.add_argument("--strict", action="store_true", help="exit 1 when a run breaks the rule")
    args = parser.parse_args(argv)
    path = args.ledger or ledger_path()
    if path is None or not path.exists() or not path.read_text(encoding="utf-8").strip():
        print(f"bench-health: SKIPPED — no ledger entries at {path} (run the benchmarks first, e.g. `make bench`)")
        return 0
    c = confusion(read(path))
    print(format_table(c))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(c, indent=1) + "\n")
    return 1 if args.strict and c["violations"] else 0


if __name__ == "__main__":
    sys.exit(main())
