"""`make bench-radish-loo`: choose the SICK-log profile by leave-one-log-out validation.

Every candidate setting (a grid over the few parameters that decide how the graph front-end copes
with long, sparse steps; see CANDIDATES) is run once on each shared Radish log and scored by ATE
against the logs' corrected poses. Then, for each of the five folds, the candidate with the smallest
*worst* ATE over the four training logs is chosen (what holds on every training log, not what is
best on average) and its ATE on the held-out log is the fold's validation figure. The defaults and
the shipped profile are scored beside. Results (ATE and the run's health verdict) are cached per
candidate and log (--cache), so a rerun only computes what is missing; an entry cached without its
verdict (an older cache) is run again. Every run goes to the health ledger (ledger.py).
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..commands.eval_traj import evaluate_files
from ..native import shared_data
from ..profiles.text import load_parameters
from ..slam_runner import run_slam
from . import ledger

LOGS = ["intel", "aces", "csail", "freiburg-079", "seattle"]

# Always on: match every skipped node once the trajectory is known, and longer scan chains as
# loop-closure targets (both only add evidence).
BASE = {"constraint_builder.final_sweep": 1.0, "constraint_builder.chain_half_length": 15.0}
GRID = {
    "real_time_correlative_scan_matcher.recent_scans": [0.0, 10.0],
    "real_time_correlative_scan_matcher.linear_search_window": [0.3, 0.6],
    "real_time_correlative_scan_matcher.angular_search_window": [0.3, 0.7],
    "ceres_scan_matcher.translation_anchor": [1.0, 0.0],
    "optimization_problem.odometry_rotation_weight": [2000.0, 400.0],
}


def candidates() -> dict[str, dict[str, float]]:
    out: dict[str, dict[str, float]] = {}
    keys = list(GRID)
    for values in itertools.product(*(GRID[k] for k in keys)):
        params = dict(BASE)
        params.update(zip(keys, values))
        out["grid-" + "-".join(f"{v:g}" for v in values)] = params
    return out


def _run(log: Path, params: dict[str, float], tmp: Path) -> dict[str, Any]:
    """The cache entry of one run: its ATE and its health verdict."""
    traj = tmp / "traj.txt"
    fig = run_slam(log, traj_out=traj, params=params).figures
    ate = float(evaluate_files(str(traj), str(log))["slam"]["ate"]["rmse_m"])
    return {"ate_m": ate, "health": fig["health"], "health_flags": int(fig["health_flags"])}


def _complete(entry: Any) -> bool:
    return isinstance(entry, dict) and {"ate_m", "health", "health_flags"} <= set(entry)


def choose(table: dict[str, dict[str, float]], train: list[str]) -> str:
    """The candidate whose worst ATE over the training logs is smallest (ties: smaller mean)."""
    def key(name: str) -> tuple[float, float]:
        v = [table[name][log] for log in train]
        return max(v), sum(v) / len(v)
    return min((n for n in table if n.startswith("grid-")), key=key)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.radish_loo", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cache", type=Path, default=Path("build/bench/radish-loo.json"),
                        help="JSON cache of ATE per candidate and log")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel")
    parser.add_argument("--json", help="write the folds as JSON")
    args = parser.parse_args(argv)
    radish = shared_data() / "radish"
    logs = {n: radish / f"{n}-noisy.log.gz" for n in LOGS}
    missing = [str(p) for p in logs.values() if not p.exists()]
    if missing:
        print(f"bench-radish-loo: SKIPPED — shared Radish logs missing: {', '.join(missing)}")
        return 0
    cands = {"defaults": {}, "shipped radish-sick-lms": load_parameters("radish-sick-lms"), **candidates()}
    cache: dict[str, dict[str, Any]] = json.loads(args.cache.read_text()) if args.cache.exists() else {}
    todo = [(c, n) for c in cands for n in LOGS if not _complete(cache.get(c, {}).get(n))]

    def work(item: tuple[str, str]) -> tuple[str, str, dict[str, Any]]:
        c, n = item
        with tempfile.TemporaryDirectory() as tmp:
            return c, n, _run(logs[n], cands[c], Path(tmp))

    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for c, n, entry in tqdm(pool.map(work, todo), total=len(todo), desc="candidate x log", unit="run"):
            cache.setdefault(c, {})[n] = entry
            args.cache.parent.mkdir(parents=True, exist_ok=True)
            args.cache.write_text(json.dumps(cache, indent=1, sort_keys=True) + "\n")
    for c in cands:
        for n in LOGS:
            e = cache[c][n]
            # the candidate's name is its tag: grid values in GRID's order (printed below the folds)
            ledger.record("bench-radish-loo", n, "graph", c, e["ate_m"], health=e["health"],
                          health_flags=e["health_flags"])
    table = {c: {n: float(cache[c][n]["ate_m"]) for n in LOGS} for c in cands}
    folds = []
    for held in LOGS:
        train = [n for n in LOGS if n != held]
        pick = choose(table, train)
        folds.append({"held_out": held, "chosen": pick, "params": cands[pick],
                      "train_worst_m": max(table[pick][n] for n in train), "validation_m": table[pick][held]})
    print("\nleave-one-log-out on the Radish logs (ATE m; chosen: smallest worst ATE over the training logs)")
    print(f"{'held out':14} {'chosen':34} {'train worst':>11} {'validation':>10}")
    for f in folds:
        print(f"{f['held_out']:14} {f['chosen']:34} {f['train_worst_m']:11.3f} {f['validation_m']:10.3f}")
    print("grid values, in order: " + ", ".join(GRID))
    print(f"\n{'setting':34} " + " ".join(f"{n:>12}" for n in LOGS) + f" {'worst':>8}")
    for c in ["defaults", "shipped radish-sick-lms", *sorted({f['chosen'] for f in folds})]:
        v = [table[c][n] for n in LOGS]
        print(f"{c:34} " + " ".join(f"{x:12.3f}" for x in v) + f" {max(v):8.3f}")
    worst = max(f["validation_m"] for f in folds)
    print(f"\nworst held-out fold: {worst:.3f} m" + ("" if math.isfinite(worst) else " (a run failed)"))
    if args.json:
        health = {c: {n: cache[c][n]["health"] for n in LOGS} for c in cands}
        Path(args.json).write_text(json.dumps({"folds": folds, "table": table, "health": health}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
