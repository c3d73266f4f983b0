"""The core's pose-graph solver against Ceres on the shared benchmarks (skipped without the data),
plus the output parsing and the programs' error paths (need only the built programs)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rangeslam.benchmarks import solver as solver_bench
from rangeslam.errors import InputError, NativeError
from rangeslam.native import binary, run_native

GRAPH_DIR = solver_bench.posegraph_dir()


def _require_programs() -> None:
    try:
        binary(solver_bench.CORE)
        binary(solver_bench.CERES)
    except NativeError as exc:  # a test target that cannot run its programs must fail, not skip
        pytest.fail(str(exc))


def test_parse_output_reads_key_value_lines() -> None:
    text = ("solver: rangeslam\nfile: /a:b.g2o\ninitial_cost: 12.5\nfinal_cost: 0.25\niterations: 7\n"
            "successful_steps: 6\nconverged: 1\ntime_ms_median: 3.5\narena_bytes: 4096\n"
            "factor_blocks: 12\n")
    fields = solver_bench.parse_output(text)
    assert fields["file"] == "/a:b.g2o"
    run = solver_bench.to_run(fields, "x.g2o")
    assert (run.final_cost, run.iterations, run.successful_steps, run.converged) == (0.25, 7, 6, True)
    assert (run.arena_bytes, run.factor_blocks) == (4096, 12)
    del fields["final_cost"]
    with pytest.raises(InputError, match="final_cost"):
        solver_bench.to_run(fields, "x.g2o")


def test_relative_difference() -> None:
    assert solver_bench.relative_difference(100.0, 100.01) == pytest.approx(0.01 / 100.01)
    assert solver_bench.relative_difference(0.0, 0.0) == 0.0
    assert solver_bench.relative_difference(-1.0, 1.0) == 2.0


def test_both_programs_report_the_line_of_bad_input(tmp_path: Path) -> None:
    _require_programs()
    bad = tmp_path / "bad.g2o"
    bad.write_text("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nEDGE_SE2 0 1 1 0 0 1 0 0 1 0\n")
    for program in (solver_bench.CORE, solver_bench.CERES):
        with pytest.raises(NativeError, match=r"bad.g2o:3: EDGE_SE2 needs 11 fields after the tag, found 10"):
            run_native(program, [str(bad)])


def test_both_programs_solve_a_small_loop_identically(tmp_path: Path) -> None:
    _require_programs()
    # A triangle with a 0.3 m inconsistency: a non-zero optimum both must reach.
    graph = tmp_path / "tri.g2o"
    graph.write_text("VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 1.5\nVERTEX_SE2 2 1 1 3.0\n"
                     "EDGE_SE2 0 1 1 0 1.5708 10 1 0 20 0 50\n"
                     "EDGE_SE2 1 2 1 0 1.5708 10 0 0 10 0 50\n"
                     "EDGE_SE2 2 0 1.3 0 1.5708 10 0 2 10 0 50\n")
    runs = [solver_bench.run_solver(p, graph, iterations=50, repeat=1, huber=None)
            for p in (solver_bench.CORE, solver_bench.CERES)]
    assert runs[0].final_cost > 1e-3
    assert runs[0].final_cost == pytest.approx(runs[1].final_cost, rel=1e-9)
    assert runs[0].initial_cost == pytest.approx(runs[1].initial_cost, rel=1e-12)


@pytest.mark.parametrize("huber", [None, 1.0])
@pytest.mark.parametrize("name", solver_bench.GRAPHS)
def test_core_final_cost_matches_ceres(name: str, huber: float | None) -> None:
    path = GRAPH_DIR / name
    if not path.is_file():
        pytest.skip(f"shared pose graph {path} not present (set RANGESLAM_SHARED_DATA): skipping")
    _require_programs()
    core = solver_bench.run_solver(solver_bench.CORE, path, iterations=100, repeat=1, huber=huber)
    ceres = solver_bench.run_solver(solver_bench.CERES, path, iterations=100, repeat=1, huber=huber)
    assert core.initial_cost == pytest.approx(ceres.initial_cost, rel=1e-12)
    rel = solver_bench.relative_difference(core.final_cost, ceres.final_cost)
    assert rel <= solver_bench.REL_TOL, (
        f"{name}: core {core.final_cost!r} vs Ceres {ceres.final_cost!r} (relative {rel:.3e})")
    assert core.final_cost < 0.25 * core.initial_cost
