"""The three front-ends (graph, hector, rbpf) side by side on the shared Radish logs and simulated worlds.

For every algorithm x dataset: wall time, scans/s, arena bytes, trajectory error (ATE against the
log's reference poses, `rangeslam eval-traj`), map error on simulated worlds (Chamfer against the
walls-only ground truth, `rangeslam eval`) and map sharpness (mean wall thickness: twice the
occupied area over the occupied perimeter). Then the growth of time and memory with the map size,
and a sweep of each algorithm's update threshold, with plots. Every run is the core via rs_run.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .. import mapserver
from ..errors import InputError, RangeslamError
from ..native import shared_data
from ..profiles.keys import ALGORITHMS
from ..profiles.text import load_parameters
from ..slam_runner import run_slam
from . import ledger

RADISH_PROFILE = Path(__file__).parents[1] / "data" / "profiles" / "radish-sick-lms.yaml"

RADISH = ("intel", "aces", "csail", "freiburg-079", "seattle")
SIM = (("sim-lidar", "lidar"), ("sim-itof", "itof"))
SIM_WORLD = "procedural:apartment:1"

# Maps large enough for the biggest Radish log (the robot goes up to 50 m from its start).
BASE_PARAMS: dict[str, dict[str, float]] = {
    "graph": {},
    "hector": {"hector.map_size": 4096},
    "rbpf": {"rbpf.map_size": 2400},
}
SIZE_SWEEP: dict[str, tuple[str, tuple[float, ...]]] = {
    "graph": ("submaps.max_cells_side", (256, 512, 1024)),
    "hector": ("hector.map_size", (1024, 2048, 4096)),
    "rbpf": ("rbpf.map_size", (800, 1600, 2400)),
}
# How time and memory grow with the building: procedural floors from a flat to a large office,
# one LiDAR tour of every room each, capacities sized to the tour (what a robot would reserve).
GROWTH_WORLDS: tuple[str, ...] = ("procedural:apartment:1", "procedural:office:1:400", "procedural:office:1:800",
                                  "procedural:office:1:1400", "procedural:office:1:2000")


def growth_params(algorithm: str, scans: int, extent_m: float) -> dict[str, float]:
    """Capacities for a tour of `scans` scans in a world `extent_m` across (longest side)."""
    if algorithm == "graph":
        return {"capacity.max_nodes": scans + 16, "capacity.max_constraints": 4 * scans + 64,
                "capacity.max_stored_points": 400 * scans}
    cells = 64 * int(np.ceil((extent_m + 10.0) / (0.025 if algorithm == "hector" else 0.05) / 64.0))
    if algorithm == "hector":  # hector keeps every scan as a node
        return {"hector.map_size": cells, "capacity.max_nodes": scans + 16}
    return {"rbpf.map_size": min(cells, 2400)}


THRESHOLD_SWEEP: dict[str, tuple[str, tuple[float, ...]]] = {
    "graph": ("motion_filter.max_distance_meters", (0.05, 0.1, 0.2, 0.4)),
    "hector": ("hector.map_update_distance_thresh", (0.1, 0.2, 0.4, 0.8)),
    "rbpf": ("rbpf.linearUpdate", (0.25, 0.5, 1.0, 2.0)),
}

EPILOG = """examples:
  python -m rangeslam.benchmarks.algorithms --out build/bench/algorithms
  python -m rangeslam.benchmarks.algorithms --out /tmp/b --quick            intel + the simulated LiDAR only
  python -m rangeslam.benchmarks.algorithms --out /tmp/b --algorithms hector,rbpf --no-sweeps
Radish logs come from $RANGESLAM_SHARED_DATA/radish (skipped with a note when absent); simulated
logs are made by `rangeslam sim` in OUT/sim. Writes OUT/results.json, OUT/table.txt and the plots
OUT/size_growth.png, OUT/threshold_sweep.png and OUT/floor_growth.png (time, memory and map error
against the floor area of procedural floors from 50 to 2000 m^2; not with --quick or --no-sweeps).
"""


def growth_datasets(out: Path) -> tuple[list[tuple[str, Path, Path, float, int, float]], list[str]]:
    """(name, log, gt, floor area m^2, scans, extent m) per growth world, simulating what is missing."""
    found, notes = [], []
    for spec in GROWTH_WORLDS:
        name = "floor-" + spec.split(":", 1)[1].replace(":", "-")
        sim_dir = out / "sim" / name
        if not (sim_dir / "log.carmen").is_file():
            try:
                cli("sim", "--world", spec, "--sensor", "lidar", "--out", str(sim_dir), "--seed", "1", "--quiet")
            except RangeslamError as exc:
                notes.append(f"skipped {name}: {exc}")
                continue
        meta = json.loads((sim_dir / "meta.json").read_text())
        area = float(meta["world_info"]["floor_area_m2"])
        res = mapserver.read_yaml(sim_dir / "gt_walls.yaml").resolution
        cells, _ = mapserver.read_pgm(sim_dir / "gt_walls.pgm")
        found.append((name, sim_dir / "log.carmen", sim_dir / "gt_walls.yaml", area, int(meta["scans"]),
                      res * max(cells.shape)))
    return found, notes


def plot_growth(rows: list[Row], areas: dict[str, float], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for alg in ALGORITHMS:
        mine = sorted((r for r in rows if r.algorithm == alg and r.dataset in areas and r.error is None),
                      key=lambda r: areas[r.dataset])
        if not mine:
            continue
        xs = [areas[r.dataset] for r in mine]
        for ax, ys in zip(axes, ([r.wall_time_s for r in mine], [(r.arena_bytes or 0) / 1e6 for r in mine],
                                 [r.chamfer_mean_m for r in mine])):
            ax.plot(xs, ys, "o-", label=alg)
    for ax, lab in zip(axes, ("wall time (s)", "arena (MB)", "Chamfer mean (m)")):
        ax.set_xlabel("floor area (m²)")
        ax.set_ylabel(lab)
        ax.set_xscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend()
    fig.suptitle("growth with the building: procedural floors, one LiDAR tour each")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


@dataclass
class Row:
    """One run: an algorithm on a dataset with a few parameters changed."""

    algorithm: str
    dataset: str
    params: dict[str, float]
    wall_time_s: float | None = None
    scans_per_s: float | None = None
    arena_bytes: int | None = None
    nodes: int | None = None
    ate_rmse_m: float | None = None
    ate_max_m: float | None = None
    odom_ate_rmse_m: float | None = None
    chamfer_mean_m: float | None = None
    wall_thickness_m: float | None = None
    particles_collapsed: int | None = None  # RBPF: particles copied from the best for want of map tiles
    health: str | None = None  # the run's map-health verdict (rs_run), ok / suspect / broken
    health_flags: int | None = None
    error: str | None = None


def wall_thickness_m(cells: np.ndarray, resolution_m: float) -> float | None:
    """Mean thickness of the occupied structure: 2 x area / perimeter (a thin wall of length L and
    thickness t has area tL and perimeter about 2L). Sharper maps give thinner walls."""
    occ = cells == 0
    area = int(occ.sum())
    if area == 0:
        return None
    p = np.pad(occ, 1)
    perimeter = int((p[1:, :] != p[:-1, :]).sum() + (p[:, 1:] != p[:, :-1]).sum())
    return 2.0 * area * resolution_m / perimeter


def cli(*args: str) -> None:
    """Runs one rangeslam subcommand in this interpreter's environment; raises on failure."""
    proc = subprocess.run([sys.executable, "-m", "rangeslam.cli", *args], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RangeslamError(f"rangeslam {args[0]} failed: {proc.stderr.strip()[-400:]}")


def datasets(out: Path, quick: bool) -> tuple[list[tuple[str, Path, Path | None]], list[str]]:
    """(name, log, ground-truth map YAML or None) for every available dataset, and notes."""
    notes: list[str] = []
    found: list[tuple[str, Path, Path | None]] = []
    radish = shared_data() / "radish"
    for name in RADISH[:1] if quick else RADISH:
        log = radish / f"{name}-noisy.log.gz"
        if log.is_file():
            found.append((name, log, None))
        else:
            notes.append(f"skipped {name}: {log} not found (set RANGESLAM_SHARED_DATA)")
    for name, sensor in SIM[:1] if quick else SIM:
        sim_dir = out / "sim" / name
        if not (sim_dir / "log.carmen").is_file():
            try:
                cli("sim", "--world", SIM_WORLD, "--sensor", sensor, "--out", str(sim_dir), "--seed", "1", "--quiet")
            except RangeslamError as exc:
                notes.append(f"skipped {name}: {exc}")
                continue
        found.append((name, sim_dir / "log.carmen", sim_dir / "gt_walls.yaml"))
    return found, notes


def run_one(algorithm: str, dataset: str, log: Path, gt: Path | None, params: dict[str, float],
            work: Path) -> Row:
    row = Row(algorithm, dataset, dict(params))
    tag = f"{algorithm}_{dataset}" + "".join(f"_{k.split('.')[-1]}{v:g}" for k, v in sorted(params.items()))
    pgm, traj = work / f"{tag}.pgm", work / f"{tag}.txt"
    merged = {**BASE_PARAMS[algorithm], **params}
    if algorithm in ("graph", "rbpf") and dataset in RADISH:
        # The logs' profile: their odometry is too poor to anchor the graph's refinement to, and
        # their loops are too long for the RBPF's default particles (see the profile's comment).
        merged = {**load_parameters(RADISH_PROFILE), **merged}
    try:
        res = run_slam(log, map_out=pgm, traj_out=traj, params=merged, algorithm=ALGORITHMS[algorithm])
        fig = res.figures
        row.wall_time_s, row.scans_per_s = fig.get("wall_time_s"), fig.get("scans_per_s")
        row.arena_bytes, row.nodes = fig.get("arena_bytes"), fig.get("nodes")
        if algorithm == "rbpf":
            row.particles_collapsed = fig.get("particles_collapsed")
        row.health, row.health_flags = fig.get("health"), fig.get("health_flags")
        with tempfile.TemporaryDirectory() as tmp:
            j = Path(tmp) / "traj.json"
            cli("eval-traj", "--traj", str(traj), "--ref", str(log), "--json", str(j))
            doc = json.loads(j.read_text())
            row.ate_rmse_m = doc["slam"]["ate"]["rmse_m"]
            row.ate_max_m = doc["slam"]["ate"]["max_m"]
            row.odom_ate_rmse_m = doc["odometry"]["ate"]["rmse_m"]
            base = "radish-sick-lms" if algorithm in ("graph", "rbpf") and dataset in RADISH else ""
            ledger.record("bench-algorithms", dataset, algorithm,
                          ledger.params_tag({**BASE_PARAMS[algorithm], **params}, base), row.ate_rmse_m, fig)
            if gt is not None:
                e = Path(tmp) / "map.json"
                cli("eval", "--map", str(pgm.with_suffix(".yaml")), "--gt", str(gt), "--json", str(e))
                row.chamfer_mean_m = json.loads(e.read_text())["chamfer_mean_m"]
        row.wall_thickness_m = wall_thickness_m(mapserver.read_pgm(pgm)[0],
                                                mapserver.read_yaml(pgm.with_suffix(".yaml")).resolution)
    except (RangeslamError, OSError, KeyError, ValueError) as exc:
        row.error = str(exc)[-300:]
    return row


def fmt(v: float | None, spec: str) -> str:
    return "-" if v is None else format(v, spec)


def table(rows: list[Row], with_params: bool = False) -> str:
    head = (f"{'algorithm':<8} {'dataset':<13} " + (f"{'parameter':<40} " if with_params else "") + f"{'wall s':>8} {'scans/s':>8} {'arena MB':>9} {'nodes':>6} "
            f"{'ATE m':>7} {'max m':>7} {'odom m':>7} {'chamfer m':>9} {'wall m':>7} {'health':>7}")
    lines = [head, "-" * len(head)]
    for r in rows:
        par = " ".join(f"{k}={v:g}" for k, v in sorted(r.params.items()))
        lines.append(f"{r.algorithm:<8} {r.dataset:<13} " + (f"{par:<40} " if with_params else "")
                     + f"{fmt(r.wall_time_s, '8.2f')} {fmt(r.scans_per_s, '8.1f')} "
                     f"{fmt(r.arena_bytes and r.arena_bytes / 1e6, '9.1f')} {fmt(r.nodes, '6d')} "
                     f"{fmt(r.ate_rmse_m, '7.3f')} {fmt(r.ate_max_m, '7.3f')} {fmt(r.odom_ate_rmse_m, '7.3f')} "
                     f"{fmt(r.chamfer_mean_m, '9.4f')} {fmt(r.wall_thickness_m, '7.3f')} {r.health or '-':>7}"
                     + (f"  ERROR {r.error}" if r.error else ""))
    collapsed = [r for r in rows if r.particles_collapsed]
    if collapsed:
        lines.append("RBPF map pool short (particles replaced by the best): "
                     + ", ".join(f"{r.dataset} {r.particles_collapsed}" for r in collapsed))
    return "\n".join(lines)


def plot_sweeps(rows: list[Row], sweeps: dict[str, tuple[str, tuple[float, ...]]], metrics: tuple[str, str],
                path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    algs = [a for a in sweeps if any(r.algorithm == a for r in rows)]
    fig, axes = plt.subplots(2, len(algs), figsize=(4.2 * len(algs), 6.5), squeeze=False)
    for col, alg in enumerate(algs):
        key = sweeps[alg][0]
        mine = [r for r in rows if r.algorithm == alg and key in r.params]
        for row_i, metric in enumerate(metrics):
            ax = axes[row_i][col]
            xs = [r.params[key] for r in mine if getattr(r, metric) is not None]
            ys = [getattr(r, metric) for r in mine if getattr(r, metric) is not None]
            if metric == "arena_bytes":
                ys = [y / 1e6 for y in ys]
            ax.plot(xs, ys, "o-")
            ax.set_xscale("log")
            ax.set_xlabel(key)
            ax.set_ylabel({"ate_rmse_m": "ATE rmse (m)", "wall_time_s": "wall time (s)",
                           "arena_bytes": "arena (MB)"}[metric])
            ax.grid(True, alpha=0.3)
            if row_i == 0:
                ax.set_title(f"{alg} ({mine[0].dataset if mine else '-'})")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rangeslam.benchmarks.algorithms", description=__doc__,
                                     epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="output directory")
    parser.add_argument("--algorithms", default="graph,hector,rbpf", help="comma-separated subset")
    parser.add_argument("--quick", action="store_true", help="intel and the simulated LiDAR only")
    parser.add_argument("--no-sweeps", action="store_true", help="only the algorithm x dataset table")
    args = parser.parse_args(argv)
    algs = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    unknown = [a for a in algs if a not in ALGORITHMS]
    try:
        if unknown:
            raise InputError(f"unknown algorithm(s) {', '.join(unknown)}; choose from {', '.join(ALGORITHMS)}")
        args.out.mkdir(parents=True, exist_ok=True)
        work = args.out / "runs"
        work.mkdir(exist_ok=True)
        found, notes = datasets(args.out, args.quick)
        if not found:
            raise InputError("no dataset available: " + "; ".join(notes))
        jobs: list[tuple[str, str, Path, Path | None, dict[str, float]]] = [
            (a, name, log, gt, {}) for a in algs for name, log, gt in found]
        # Sweeps, one knob at a time, on the first simulated log (dense scans: every threshold
        # matters there; Radish scans are about 1 m apart), else on the first dataset.
        name0, log0, gt0 = next((d for d in found if d[2] is not None), found[0])
        if not args.no_sweeps:
            for sweeps in (SIZE_SWEEP, THRESHOLD_SWEEP):
                for a in algs:
                    key, values = sweeps[a]
                    jobs += [(a, name0, log0, gt0, {key: v}) for v in values]
        growth: list[tuple[str, Path, Path, float, int, float]] = []
        if not args.no_sweeps and not args.quick:
            growth, gnotes = growth_datasets(args.out)
            notes += gnotes
        growth_jobs = [(a, name, log, gt, growth_params(a, scans, extent))
                       for name, log, gt, _area, scans, extent in growth for a in algs]
        rows: list[Row] = []
        for a, name, log, gt, params in tqdm(jobs + growth_jobs, desc="bench-algorithms", unit="run"):
            rows.append(run_one(a, name, log, gt, params, work))
        growth_names = {g[0] for g in growth}
    except RangeslamError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    main_rows = [r for r in rows if not r.params]
    growth_rows = [r for r in rows if r.dataset in growth_names]
    rows_sweep = [r for r in rows if r.params and r.dataset not in growth_names]
    text = table(main_rows)
    if not args.no_sweeps:
        text += "\n\nmap size and update threshold sweeps on " + name0 + ":\n"
        text += table(rows_sweep, with_params=True)
        plot_sweeps([r for r in rows_sweep if any(k == SIZE_SWEEP[r.algorithm][0] for k in r.params)], SIZE_SWEEP,
                    ("wall_time_s", "arena_bytes"), args.out / "size_growth.png",
                    f"time and memory against map size ({name0})")
        plot_sweeps([r for r in rows_sweep if any(k == THRESHOLD_SWEEP[r.algorithm][0] for k in r.params)],
                    THRESHOLD_SWEEP, ("ate_rmse_m", "wall_time_s"), args.out / "threshold_sweep.png",
                    f"update thresholds ({name0})")
    if growth_rows:
        areas = {g[0]: g[3] for g in growth}
        text += "\n\ngrowth with the floor area (procedural floors, capacities sized to each tour):\n"
        text += "\n".join(f"{g[0]}: {g[3]:.0f} m^2, {g[4]} scans, {g[5]:.1f} m across" for g in growth) + "\n"
        text += table(growth_rows, with_params=False)
        plot_growth(growth_rows, areas, args.out / "floor_growth.png")
    for n in notes:
        text += f"\nnote: {n}"
    print(text)
    (args.out / "table.txt").write_text(text + "\n")
    (args.out / "results.json").write_text(json.dumps([asdict(r) for r in rows], indent=2) + "\n")
    return 1 if any(r.error for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
