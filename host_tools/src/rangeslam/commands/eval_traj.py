"""`rangeslam eval-traj`: trajectory errors of a SLAM run against the pose fields of its log."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..carmen import read_carmen
from ..errors import InputError
from ..trajectory import Trajectory, apply_se2, evaluate, load_trajectory, match

EPILOG = """examples:
  rangeslam eval-traj --traj out/intel.txt --ref ../shared/data/radish/intel-noisy.log.gz
  rangeslam eval-traj --traj out/sim.txt --ref sim/log.carmen --json out/traj.json --plot out/traj.png
  rangeslam eval-traj --traj out/a.txt --ref log.gz --match stamp --max-dt 0.02

TRAJ has one `stamp x y theta` line per scan, in scan order (what `rangeslam run --traj-out` writes).
The reference is the pose field of each scan of LOG (FLASER x y theta, ROBOTLASER1 robot pose),
matched by scan index when the counts agree, else by stamp. ATE is the position RMSE after the best
rigid SE(2) fit; relations are Kuemmerle-style errors over consecutive scans and over pairs 1 m and
10 m apart along the reference. The log's own odometry is scored the same way, as a baseline.
"""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval-traj", help="ATE and relative errors of a trajectory against a log's poses",
                       description="Score a trajectory against the reference poses of a CARMEN log.",
                       epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--traj", required=True, help="trajectory file: `stamp x y theta` per scan")
    p.add_argument("--ref", required=True, help="CARMEN log (plain or .gz) whose scans carry reference poses")
    p.add_argument("--json", help="write the numbers to this JSON file")
    p.add_argument("--plot", help="write a picture of the aligned trajectories (PNG)")
    p.add_argument("--match", default="auto", choices=["auto", "index", "stamp"],
                   help="how poses are paired with reference scans (default: auto)")
    p.add_argument("--max-dt", type=float, default=0.05, help="stamp matching tolerance in seconds")
    p.add_argument("--ref-frame", default="robot", choices=["robot", "laser"],
                   help="ROBOTLASER1 reference: robot pose (default) or laser pose, for a trajectory "
                        "of the laser frame; the odometry baseline follows the same frame")
    p.set_defaults(func=run)


def _row(name: str, m: dict[str, Any]) -> list[str]:
    a = m["ate"]
    cells = [name, f"{a['rmse_m']:.3f}", f"{a['mean_m']:.3f}", f"{a['median_m']:.3f}", f"{a['max_m']:.3f}",
             f"{a['rot_rmse_deg']:.2f}"]
    return cells


def _print_report(results: dict[str, Any]) -> None:
    print(f"matched {results['matched']} poses ({results['match']}) of {results['traj_poses']} "
          f"against {results['ref_scans']} reference scans")
    head = ["", "ATE rmse m", "mean m", "median m", "max m", "rot rmse deg"]
    rows = [_row("slam", results["slam"])]
    if "odometry" in results:
        rows.append(_row("odometry", results["odometry"]))
    widths = [max(len(r[i]) for r in [head, *rows]) for i in range(len(head))]
    for r in [head, *rows]:
        print("  ".join(c.rjust(w) for c, w in zip(r, widths)))
    print()
    print("relations (mean +/- std)          trans abs m        trans sqr m^2       rot abs deg        "
          "rot sqr deg^2")
    for who in ("slam", "odometry"):
        if who not in results:
            continue
        for key, rel in results[who]["relations"].items():
            if rel["pairs"] == 0:
                print(f"  {who:8s} {key:11s}    no pairs")
                continue
            cells = [f"{rel[k]['mean']:.4f} +/- {rel[k]['std']:.4f}"
                     for k in ("trans_abs_m", "trans_sqr_m2", "rot_abs_deg", "rot_sqr_deg2")]
            print(f"  {who:8s} {key:11s} n={rel['pairs']:<6d} " + "  ".join(f"{c:18s}" for c in cells))


def _plot(path: str, ref: np.ndarray, est: np.ndarray, odo: np.ndarray | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(ref[:, 0], ref[:, 1], "k-", lw=1.5, label="reference")
    ax.plot(est[:, 0], est[:, 1], "b-", lw=1.0, label="SLAM (aligned)")
    if odo is not None:
        ax.plot(odo[:, 0], odo[:, 1], "r:", lw=1.0, label="odometry (aligned)")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="best")
    ax.grid(True, alpha=0.3)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    return np.stack([a[:, 0] + c * b[:, 0] - s * b[:, 1], a[:, 1] + s * b[:, 0] + c * b[:, 1],
                     (a[:, 2] + b[:, 2] + np.pi) % (2 * np.pi) - np.pi], axis=1)


def evaluate_files(traj_path: str, ref_path: str, by: str = "auto", max_dt: float = 0.05,
                   plot: str | None = None, ref_frame: str = "robot") -> dict[str, Any]:
    """The numbers eval-traj prints, as a dict (importable by other tools)."""
    est = load_trajectory(traj_path)
    log = read_carmen(ref_path)
    ref = Trajectory(stamps=log.stamps(), poses=log.reference_poses(ref_frame), source=ref_path)
    ie, ir = match(est, ref, by=by, max_dt=max_dt)
    results: dict[str, Any] = {"traj": traj_path, "ref": ref_path, "ref_frame": ref_frame,
                               "traj_poses": len(est),
                               "ref_scans": len(ref), "matched": int(ie.size),
                               "match": "index" if (by == "index" or (by == "auto" and len(est) == len(ref)))
                               else "stamp"}
    e, r = est.poses[ie], ref.poses[ir]
    results["slam"] = evaluate(e, r)
    odo_poses, policy = log.odometry_poses()
    if ref_frame == "laser":
        odo_poses = _compose(odo_poses, log.sensor_offsets())
    o = odo_poses[ir]
    odo_ok = np.isfinite(o).all(axis=1) & np.isfinite(r).all(axis=1)
    if odo_ok.sum() >= 2:
        results["odometry"] = evaluate(o, r)
        results["odometry"]["pairing"] = policy
        results["odometry"]["n"] = int(odo_ok.sum())
    if plot:
        fs = results["slam"]["ate"]["fit"]
        ea = apply_se2(fs["theta_rad"], np.array([fs["tx_m"], fs["ty_m"]]), e)
        oa = None
        if "odometry" in results:
            fo = results["odometry"]["ate"]["fit"]
            oa = apply_se2(fo["theta_rad"], np.array([fo["tx_m"], fo["ty_m"]]), o[odo_ok])
        _plot(plot, r, ea, oa)
    return results


def run(args: argparse.Namespace) -> int:
    if not math.isfinite(args.max_dt) or args.max_dt <= 0:
        raise InputError("--max-dt must be a positive number of seconds")
    results = evaluate_files(args.traj, args.ref, by=args.match, max_dt=args.max_dt, plot=args.plot,
                             ref_frame=args.ref_frame)
    _print_report(results)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")
        print(f"\nwrote {args.json}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0
