"""The core's pose-graph solver (rs_pgsolve.h, run by rs_pgo) against Ceres (ceres_pgsolve) on the shared benchmarks.

Both programs read the same file with the same reader, start from the same initial guess (the
file's vertices), hold the same pose, run the same iteration limit and tolerances and print the
same "key: value" lines; this module runs them, compares final costs and tabulates times.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from ..errors import InputError, RangeslamError
from ..native import run_native, shared_data

GRAPHS: tuple[str, ...] = ("intel.g2o", "intel.toro.graph", "csail.toro.graph", "w100.graph")
REL_TOL = 1e-4
CORE, CERES = "rs_pgo", "ceres_pgsolve"

EPILOG = """examples:
  python -m rangeslam.benchmarks.solver check                 core vs Ceres final costs, exit 1 on mismatch
  python -m rangeslam.benchmarks.solver bench --repeat 3      times, ratio core/Ceres, costs, arena bytes
  python -m rangeslam.benchmarks.solver bench --huber 1 --plot /tmp/solver.png
The graphs are read from $RANGESLAM_SHARED_DATA/posegraphs (default ../shared/data/posegraphs);
the programs by the search order of rangeslam.native (docs/install.md).
"""


@dataclass(frozen=True)
class SolverRun:
    """The figures one program printed for one graph."""

    solver: str
    graph: str
    initial_cost: float
    final_cost: float
    iterations: int
    successful_steps: int
    converged: bool
    time_ms_median: float
    arena_bytes: int | None
    factor_blocks: int | None


def parse_output(text: str) -> dict[str, str]:
    """The "key: value" lines of rs_pgo / ceres_pgsolve as a dict (first colon splits)."""
    fields: dict[str, str] = {}
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields[key.strip()] = value.strip()
    return fields


def to_run(fields: dict[str, str], graph: str) -> SolverRun:
    """Builds a SolverRun; InputError naming the missing or malformed field."""
    try:
        return SolverRun(
            solver=fields["solver"],
            graph=graph,
            initial_cost=float(fields["initial_cost"]),
            final_cost=float(fields["final_cost"]),
            iterations=int(fields["iterations"]),
            successful_steps=int(fields["successful_steps"]),
            converged=fields["converged"] == "1",
            time_ms_median=float(fields["time_ms_median"]),
            arena_bytes=int(fields["arena_bytes"]) if "arena_bytes" in fields else None,
            factor_blocks=int(fields["factor_blocks"]) if "factor_blocks" in fields else None,
        )
    except KeyError as exc:
        raise InputError(f"solver output for {graph} lacks the field {exc.args[0]!r}") from exc
    except ValueError as exc:
        raise InputError(f"solver output for {graph} has a malformed field: {exc}") from exc


def relative_difference(a: float, b: float) -> float:
    """|a - b| / max(|a|, |b|), 0 when both are 0."""
    scale = max(abs(a), abs(b))
    return 0.0 if scale == 0.0 else abs(a - b) / scale


def posegraph_dir() -> Path:
    return shared_data() / "posegraphs"


def run_solver(program: str, graph: Path, *, iterations: int, repeat: int, huber: float | None,
               timeout: float = 600.0) -> SolverRun:
    """Runs one program on one graph; NativeError (with its stderr) when it fails."""
    args = [str(graph), "--iterations", str(iterations), "--repeat", str(repeat)]
    if huber is not None:
        args += ["--huber", repr(huber)]
    proc = run_native(program, args, timeout=timeout)
    return to_run(parse_output(proc.stdout), graph.name)


def available_graphs(names: tuple[str, ...] = GRAPHS) -> list[Path]:
    """The benchmark graphs present; InputError saying where it looked when there are none."""
    folder = posegraph_dir()
    paths = [folder / n for n in names if (folder / n).is_file()]
    if not paths:
        raise InputError(f"no pose graphs found in {folder} (set RANGESLAM_SHARED_DATA)")
    return paths


def write_synthetic_graph(path: Path, num_poses: int = 3000, closures_per_pose: int = 8,
                          seed: int = 1) -> int:
    """A SLAM-like g2o graph: laps around a 30 x 20 m loop (0.25 m steps), odometry edges plus up to
    closures_per_pose loop closures to earlier poses within 2 m, noisy measurements, and the
    chained odometry as initial guess. Deterministic for a seed; returns the number of edges."""
    import numpy as np
    from scipy.spatial import cKDTree

    rng = np.random.default_rng(seed)
    arc = np.arange(num_poses) * 0.25
    lap = arc % 100.0
    x = np.select([lap < 30, lap < 50, lap < 80], [lap, np.full_like(lap, 30.0), 80.0 - lap], 0.0)
    y = np.select([lap < 30, lap < 50, lap < 80], [np.zeros_like(lap), lap - 30.0, np.full_like(lap, 20.0)],
                  100.0 - lap)
    pts = np.stack([x + 0.5 * np.sin(arc / 7.0), y + 0.5 * np.cos(arc / 5.0)], axis=1)
    yaw = np.zeros(num_poses)
    step = np.diff(pts, axis=0)
    yaw[1:] = np.arctan2(step[:, 1], step[:, 0])
    yaw[0] = yaw[1]
    pairs = [(i, i + 1) for i in range(num_poses - 1)]
    tree = cKDTree(pts)
    for i in range(num_poses):
        near = [j for j in tree.query_ball_point(pts[i], 2.0) if j < i - 20]
        rng.shuffle(near)
        pairs += [(j, i) for j in near[:closures_per_pose]]
    meas = {}
    for i, j in pairs:
        c, s = np.cos(yaw[i]), np.sin(yaw[i])
        dx, dy = pts[j] - pts[i]
        z = np.array([c * dx + s * dy, -s * dx + c * dy, (yaw[j] - yaw[i] + np.pi) % (2 * np.pi) - np.pi])
        meas[(i, j)] = z + rng.normal(0.0, [0.02, 0.02, 0.005])
    guess = np.zeros((num_poses, 3))
    guess[0] = [pts[0, 0], pts[0, 1], yaw[0]]
    for i in range(num_poses - 1):
        z = meas[(i, i + 1)]
        c, s = np.cos(guess[i, 2]), np.sin(guess[i, 2])
        guess[i + 1] = guess[i] + [c * z[0] - s * z[1], s * z[0] + c * z[1], z[2]]
    lines = [f"VERTEX_SE2 {i} {g[0]:.9f} {g[1]:.9f} {g[2]:.9f}" for i, g in enumerate(guess)]
    lines += [f"EDGE_SE2 {i} {j} {z[0]:.9f} {z[1]:.9f} {z[2]:.9f} 2500 0 0 2500 0 40000"
              for (i, j), z in meas.items()]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return len(pairs)


def run_pairs(graphs: list[Path], *, iterations: int, repeat: int, huber: float | None
              ) -> list[tuple[SolverRun, SolverRun]]:
    pairs = []
    for graph in tqdm(graphs, desc="pose graphs", unit="graph", file=sys.stderr):
        ceres = run_solver(CERES, graph, iterations=iterations, repeat=repeat, huber=huber)
        core = run_solver(CORE, graph, iterations=iterations, repeat=repeat, huber=huber)
        pairs.append((core, ceres))
    return pairs


def format_table(pairs: list[tuple[SolverRun, SolverRun]]) -> str:
    head = (f"{'graph':<22} {'ceres_ms':>9} {'core_ms':>9} {'core/ceres':>10} {'ceres_cost':>16} "
            f"{'core_cost':>16} {'rel_diff':>9} {'iters c/C':>9} {'arena_bytes':>11} {'L_blocks':>8}")
    rows = [head]
    for core, ceres in pairs:
        ratio = core.time_ms_median / ceres.time_ms_median if ceres.time_ms_median > 0 else float("inf")
        rows.append(
            f"{core.graph:<22} {ceres.time_ms_median:9.2f} {core.time_ms_median:9.2f} {ratio:10.3f} "
            f"{ceres.final_cost:16.10g} {core.final_cost:16.10g} "
            f"{relative_difference(core.final_cost, ceres.final_cost):9.2e} "
            f"{f'{core.iterations}/{ceres.iterations}':>9} {core.arena_bytes or 0:11d} "
            f"{core.factor_blocks or 0:8d}")
    return "\n".join(rows)


def plot_times(pairs: list[tuple[SolverRun, SolverRun]], out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [core.graph for core, _ in pairs]
    xs = range(len(names))
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.bar([x - 0.2 for x in xs], [c.time_ms_median for _, c in pairs], 0.4, label="Ceres")
    ax.bar([x + 0.2 for x in xs], [c.time_ms_median for c, _ in pairs], 0.4, label="rangeslam core")
    ax.set_xticks(list(xs), names)
    ax.set_ylabel("median wall time (ms)")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("Pose-graph solve: Levenberg-Marquardt, sparse Cholesky, one thread")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def cmd_check(args: argparse.Namespace) -> int:
    pairs = run_pairs(available_graphs(), iterations=args.iterations, repeat=1, huber=args.huber)
    bad = 0
    for core, ceres in pairs:
        rel = relative_difference(core.final_cost, ceres.final_cost)
        ok = rel <= args.rel_tol
        bad += not ok
        print(f"{'ok ' if ok else 'BAD'} {core.graph:<18} core {core.final_cost:.12g}  ceres "
              f"{ceres.final_cost:.12g}  rel {rel:.2e} (tolerance {args.rel_tol:g})")
    return 1 if bad else 0


def cmd_bench(args: argparse.Namespace) -> int:
    graphs = available_graphs() if posegraph_dir().is_dir() else []
    if args.synthetic > 0:
        out = Path(args.work_dir) / f"synthetic-{args.synthetic}.g2o"
        edges = write_synthetic_graph(out, args.synthetic)
        print(f"synthetic graph: {out} ({args.synthetic} poses, {edges} edges)")
        graphs.append(out)
    if not graphs:
        raise InputError(f"no pose graphs in {posegraph_dir()} and --synthetic 0: nothing to bench")
    pairs = run_pairs(graphs, iterations=args.iterations, repeat=args.repeat, huber=args.huber)
    loss = f"Huber {args.huber:g} on loop closures" if args.huber else "no robust loss"
    print(f"bench-solver: {args.iterations} LM iterations max, {loss}, medians of {args.repeat} runs "
          f"(time = init + solve for the core, problem build + Solve for Ceres; one thread each)")
    print(format_table(pairs))
    if args.plot:
        plot_times(pairs, Path(args.plot))
        print(f"plot: {args.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m rangeslam.benchmarks.solver",
        description="Cross-check and benchmark the core's pose-graph solver against Ceres.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="mode", required=True)
    for name, func, helptext in (("check", cmd_check, "compare final costs"),
                                 ("bench", cmd_bench, "time both and tabulate")):
        p = sub.add_parser(name, help=helptext, epilog=EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("--iterations", type=int, default=100, help="LM iterations (default 100)")
        p.add_argument("--huber", type=float, default=None, help="Huber scale on loop closures")
        if name == "check":
            p.add_argument("--rel-tol", type=float, default=REL_TOL, help="relative cost tolerance")
        else:
            p.add_argument("--repeat", type=int, default=3, help="runs per median (default 3)")
            p.add_argument("--plot", default=None, help="write a bar chart of the times (PNG)")
            p.add_argument("--synthetic", type=int, default=3000,
                           help="also a generated SLAM-like graph of N poses, about 8 N edges (0: off)")
            p.add_argument("--work-dir", default="build/solver_bench", help="where it is written")
        p.set_defaults(func=func)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.iterations < 1 or getattr(args, "repeat", 1) < 1:
        print("solver_bench: error: --iterations and --repeat must be >= 1", file=sys.stderr)
        return 2
    try:
        return int(args.func(args))
    except RangeslamError as exc:
        print(f"solver_bench: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
