"""Alignment benchmark (`make bench-eval`): random rigid offsets of the shared ground-truth worlds,
re-rendered clean or degraded, must be recovered; prints success rates and the evaluation time.

    python -m rangeslam.evaluation.bench --trials 200
"""

from __future__ import annotations

import argparse
import resource
import statistics
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np
from tqdm import tqdm

from ..native import shared_data
from . import synthetic as syn
from .chamfer import chamfer
from .evaluate import GroundTruth, evaluate_maps, evaluate_occupancy_maps
from .maps import load_map, save_map
from .transform import transform_error

WORLDS = ("hospital_section", "simple_rooms", "small_house", "cave")
DEGRADED_KINDS = ("noise", "missing", "furniture", "bend", "combined")
CLEAN_TOL = (0.01, 0.2)  # metres at the map centroid, degrees
DEGRADED_TOL = (0.05, 1.0)


def degrade_kind(points: np.ndarray, kind: str, rng: np.random.Generator, spacing_m: float) -> np.ndarray:
    kw = {"noise": {"noise_m": 0.05}, "missing": {"missing_fraction": 0.3},
          "furniture": {"furniture": 8}, "bend": {"bend_deg": 2.0},
          "combined": {"noise_m": 0.05, "missing_fraction": 0.3, "furniture": 8, "bend_deg": 2.0}}[kind]
    return syn.degrade(points, rng, spacing_m=spacing_m, **kw)


def _cpu_s() -> float:
    """CPU seconds of this process and its finished children (ceres_align)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timing_runs(world_dir: Path, runs: int, seed: int) -> dict[str, float]:
    """Median wall time of evaluate_maps on hospital_section from files (cold: loads and prepares the
    ground truth every time) and with a prepared GroundTruth (warm), and of the in-process baseline:
    scoring alone (Chamfer with the true transform, no alignment)."""
    gt_yaml = world_dir / "hospital_section.yaml"
    gt_map = load_map(gt_yaml)
    rng = np.random.default_rng(seed)
    prepared = GroundTruth(gt_map)
    pts = syn.map_points(gt_map, mask=prepared.prepared.mask)
    cold, warm, base, cold_cpu = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            truth = syn.random_transform(rng)
            slam = syn.render_in_map_frame(pts, truth, gt_map.resolution_m)
            yaml_path = save_map(slam, Path(tmp) / f"map{k}.pgm")
            t, c = time.perf_counter(), _cpu_s()
            evaluate_maps(yaml_path, gt_yaml)
            cold.append(time.perf_counter() - t)
            cold_cpu.append(_cpu_s() - c)
            t = time.perf_counter()
            evaluate_occupancy_maps(load_map(yaml_path), prepared)
            warm.append(time.perf_counter() - t)
            t = time.perf_counter()
            m = load_map(yaml_path)
            rows, cols = np.nonzero(m.occupied())
            chamfer(truth.apply(m.cell_centres(rows, cols)), prepared.points, prepared.tree)
            base.append(time.perf_counter() - t)
    return {"cold": statistics.median(cold), "warm": statistics.median(warm), "base": statistics.median(base),
            "cold_cpu": statistics.median(cold_cpu)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rangeslam.evaluation.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=200)
    ap.add_argument("--seed", type=int, default=20261212)
    ap.add_argument("--worlds", type=Path, default=None, help="folder of world YAMLs (default: shared data)")
    ap.add_argument("--timing-runs", type=int, default=9)
    args = ap.parse_args(argv)
    world_dir = args.worlds or shared_data() / "worlds"
    missing = [w for w in WORLDS if not (world_dir / f"{w}.yaml").exists()]
    if missing:
        print(f"bench-eval: SKIPPED: shared worlds not found in {world_dir} (missing {', '.join(missing)}); "
              "set RANGESLAM_SHARED_DATA")
        return 0

    rng = np.random.default_rng(args.seed)
    worlds = {}
    for w in WORLDS:
        gt_map = load_map(world_dir / f"{w}.yaml")
        gt = GroundTruth(gt_map)
        # A range sensor sees wall surfaces only: the simulated maps are made from those.
        worlds[w] = (gt_map, gt, syn.map_points(gt_map, mask=gt.prepared.mask))
    outcome: dict[str, list[bool]] = defaultdict(list)
    errors: dict[str, list[tuple[float, float]]] = defaultdict(list)
    failures: list[str] = []
    for i in tqdm(range(args.trials), desc="bench-eval", unit="trial", file=sys.stderr):
        w = WORLDS[(i // 2) % len(WORLDS)]
        gt_map, gt, pts = worlds[w]
        clean = i % 2 == 0
        kind = "clean" if clean else DEGRADED_KINDS[(i // 2) % len(DEGRADED_KINDS)]
        truth = syn.random_transform(rng)
        if not clean:
            pts = degrade_kind(pts, kind, rng, gt_map.resolution_m / 2)
        slam = syn.render_in_map_frame(pts, truth, gt_map.resolution_m)
        tol = CLEAN_TOL if clean else DEGRADED_TOL
        try:
            result = evaluate_occupancy_maps(slam, gt)
            rows, cols = np.nonzero(slam.occupied())
            centroid = slam.cell_centres(rows, cols).mean(axis=0)
            et, er = transform_error(result.transform, truth, at=centroid)
            ok = et <= tol[0] and er <= tol[1]
            errors["clean" if clean else "degraded"].append((et, er))
            detail = f"{et * 100:.2f} cm {er:.3f} deg, chamfer {result.chamfer_mean_m * 100:.2f} cm"
        except Exception as exc:  # noqa: BLE001 - a crash is a failed trial, reported, never dropped
            ok, detail = False, f"error: {exc}"
        outcome["clean" if clean else "degraded"].append(ok)
        outcome[f"{w}/{kind}"].append(ok)
        if not ok:
            failures.append(f"  trial {i}: {w} {kind} {truth}: {detail}")

    def rate(key: str) -> str:
        v = outcome[key]
        return f"{100.0 * sum(v) / len(v):6.1f} % ({sum(v)}/{len(v)})" if v else "   n/a"

    print(f"bench-eval: {args.trials} trials on {', '.join(WORLDS)} (seed {args.seed})")
    print(f"  success clean    (<= {CLEAN_TOL[0] * 100:.0f} cm, {CLEAN_TOL[1]} deg): {rate('clean')}  target >= 99 %")
    print(f"  success degraded (<= {DEGRADED_TOL[0] * 100:.0f} cm, {DEGRADED_TOL[1]} deg): {rate('degraded')}"
          "  target >= 95 %")
    for key in ("clean", "degraded"):
        if errors[key]:
            e = np.array(errors[key])
            print(f"    {key} errors: translation median {np.median(e[:, 0]) * 1000:.1f} mm, p95 "
                  f"{np.percentile(e[:, 0], 95) * 1000:.1f} mm; rotation median {np.median(e[:, 1]):.3f} deg, "
                  f"p95 {np.percentile(e[:, 1], 95):.3f} deg")
    for key in sorted(k for k in outcome if "/" in k):
        print(f"    {key:28s} {rate(key)}")
    if failures:
        print("  failures:")
        print("\n".join(failures))
    if args.timing_runs > 0:
        t = timing_runs(world_dir, args.timing_runs, args.seed + 1)
        print(f"  eval time hospital_section, median of {args.timing_runs}: "
              f"cold (files, GT prepared each time) {t['cold']:.3f} s, warm (prepared GT) {t['warm']:.3f} s"
              f"  target <= 1 s")
        print(f"    cold CPU time (this process + ceres_align) median {t['cold_cpu']:.3f} s "
              "(wall exceeds CPU when other jobs share the cores)")
        print(f"    baseline in-process (load + Chamfer at the true transform) {t['base']:.3f} s; "
              f"ratio cold/baseline {t['cold'] / t['base']:.1f}x, warm/baseline {t['warm'] / t['base']:.1f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
