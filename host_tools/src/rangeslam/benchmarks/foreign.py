"""`make bench-foreign`: logs the project did not make, mapped with the defaults.

For every `NAME.log.gz` with a `NAME_gt.yaml` beside it (by default ../shared/data/sim-other, logs of
the shared worlds written by another simulator with conventions of its own): map it with the
default profile (iToF logs also with an amplitude threshold in the log's own units), then score the
trajectory (ATE against the log's true poses) and the map: the symmetric Chamfer distance against
the visible-wall ground truth, with the map placed by the trajectory's own SE(2) fit to the true
poses and refined from there (no global search, so a map whose trajectory is right but whose walls
are not cannot hide behind a better alignment), and no furniture filter (these ground truths hold
every surface the sensor saw). Odometry alone is the in-process baseline.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tqdm import tqdm

from ..commands.eval_traj import evaluate_files
from ..evaluation import EvalOptions, evaluate_maps
from ..evaluation.transform import Transform2D
from ..native import shared_data
from ..slam_runner import run_slam
from . import ledger


@dataclass(frozen=True)
class Case:
    name: str
    log: Path
    gt: Path
    params: dict[str, float]
    label: str


def _amplitude_threshold(name: str) -> float | None:
    """The sim-other README's ghost threshold for its iToF logs, in the logs' own units."""
    return 0.042 if "itof" in name else None


def find_cases(folder: Path) -> list[Case]:
    cases = []
    for log in sorted(folder.glob("*.log.gz")):
        name = log.name[: -len(".log.gz")]
        gt = folder / f"{name}_gt.yaml"
        if not gt.exists():
            continue
        cases.append(Case(name, log, gt, {}, "defaults"))
        thr = _amplitude_threshold(name)
        if thr is not None:
            cases.append(Case(name, log, gt, {"filter.min_amplitude": thr}, f"min_amplitude {thr:g}"))
    return cases


def score(case: Case, out: Path) -> dict[str, Any]:
    """Maps one log and returns its figures."""
    out.mkdir(parents=True, exist_ok=True)
    run = run_slam(case.log, map_out=out / "map.pgm", traj_out=out / "traj.txt", params=case.params)
    traj = evaluate_files(str(out / "traj.txt"), str(case.log), ref_frame="laser")
    fit = traj["slam"]["ate"]["fit"]
    guess = Transform2D(fit["tx_m"], fit["ty_m"], fit["theta_rad"])
    opts = EvalOptions(initial_guess=guess, skip_coarse=True)
    # These ground truths hold every surface the sensor saw, furniture too: keep it in the map as well.
    opts.map_rules.furniture_filter = False
    ev = evaluate_maps(out / "map.yaml", case.gt, opts)
    f = run.figures
    ledger.record("bench-foreign", case.name, "graph", ledger.params_tag(case.params), traj["slam"]["ate"]["rmse_m"], f)
    return {"log": case.name, "setting": case.label, "scans": f["scans"], "refused": f["refused"],
            "odometry_only": f.get("scans_odometry_only", 0), "no_return": f.get("beams_no_return", 0),
            "declared_max_range_m": f.get("declared_max_range_m"),
            "ate_m": traj["slam"]["ate"]["rmse_m"],
            "odometry_ate_m": traj.get("odometry", {}).get("ate", {}).get("rmse_m", math.nan),
            "chamfer_mean_m": ev.chamfer_mean_m, "chamfer_median_m": ev.chamfer_median_m,
            "health": f.get("health"), "health_flags": f.get("health_flags")}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.foreign", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--logs", type=Path, help="folder of NAME.log.gz + NAME_gt.yaml (default: shared sim-other)")
    parser.add_argument("--json", help="write the table as JSON")
    args = parser.parse_args(argv)
    folder = args.logs or shared_data() / "sim-other"
    cases = find_cases(folder) if folder.is_dir() else []
    if not cases:
        print(f"bench-foreign: SKIPPED — no NAME.log.gz with NAME_gt.yaml in {folder}")
        return 0
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, case in enumerate(tqdm(cases, desc="foreign logs", unit="log")):
            rows.append(score(case, Path(tmp) / f"{i}-{case.name}"))
    print(f"\nlogs from {folder} (ATE vs true poses; Chamfer placed by the trajectory fit)")
    print(f"{'log':26} {'setting':20} {'scans':>6} {'refused':>7} {'no return':>9} {'ATE m':>7} "
          f"{'odometry ATE m':>14} {'Chamfer mean cm':>15} {'median cm':>9}")
    for r in rows:
        print(f"{r['log']:26} {r['setting']:20} {r['scans']:6d} {r['refused']:7d} {r['no_return']:9d} "
              f"{r['ate_m']:7.3f} {r['odometry_ate_m']:14.3f} {r['chamfer_mean_m'] * 100:15.2f} "
              f"{r['chamfer_median_m'] * 100:9.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
