"""The pure parts of bench-algorithms (PGM reading, wall thickness) and the front-ends' tuning spaces."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rangeslam.benchmarks.algorithms import Row, table, wall_thickness_m
from rangeslam.errors import InputError
from rangeslam.mapserver import read_pgm
from rangeslam.tuning.space import load_space


def write_pgm(path: Path, cells: np.ndarray, comment: bool = True) -> None:
    header = b"P5\n" + (b"# made by a test\n" if comment else b"") + f"{cells.shape[1]} {cells.shape[0]}\n255\n".encode()
    path.write_bytes(header + cells.astype(np.uint8).tobytes())


def test_read_pgm_round_trips_with_comment(tmp_path: Path) -> None:
    cells = np.arange(12, dtype=np.uint8).reshape(3, 4)
    write_pgm(tmp_path / "m.pgm", cells)
    img, maxval = read_pgm(tmp_path / "m.pgm")
    assert maxval == 255 and np.array_equal(img, cells)


def test_read_pgm_reads_ascii_and_refuses_other_images(tmp_path: Path) -> None:
    (tmp_path / "a.pgm").write_bytes(b"P2\n2 1\n255\n0 7\n")
    assert read_pgm(tmp_path / "a.pgm")[0].tolist() == [[0, 7]]
    (tmp_path / "b.pgm").write_bytes(b"P6\n2 1\n255\n" + bytes(6))
    with pytest.raises(InputError, match="not a PGM image"):
        read_pgm(tmp_path / "b.pgm")


def test_wall_thickness_of_a_two_cell_wall() -> None:
    cells = np.full((20, 60), 254, dtype=np.uint8)
    cells[5:7, 5:55] = 0  # 50 x 2 cells at 5 cm: area 100, perimeter 2 * (50 + 2) = 104
    assert wall_thickness_m(cells, 0.05) == pytest.approx(2 * 100 * 0.05 / 104)
    cells[5:9, 5:55] = 0  # four cells thick: thicker
    assert wall_thickness_m(cells, 0.05) == pytest.approx(2 * 200 * 0.05 / 108)
    assert wall_thickness_m(np.full((4, 4), 254, dtype=np.uint8), 0.05) is None


def test_table_marks_errors_and_missing_values() -> None:
    text = table([Row("rbpf", "intel", {}, wall_time_s=1.5, arena_bytes=2_000_000, ate_rmse_m=0.125),
                  Row("hector", "aces", {}, error="boom")])
    lines = text.splitlines()
    assert lines[2].split()[:5] == ["rbpf", "intel", "1.50", "-", "2.0"]
    assert "0.125" in lines[2]
    assert lines[3].endswith("ERROR boom")
    assert len(lines) == 4  # no pool note when no particle collapsed


def test_table_notes_rbpf_runs_whose_map_pool_ran_short() -> None:
    text = table([Row("rbpf", "intel", {}, particles_collapsed=0),
                  Row("rbpf", "aces", {}, particles_collapsed=7)])
    assert text.splitlines()[-1] == "RBPF map pool short (particles replaced by the best): aces 7"


@pytest.mark.parametrize("name, algorithm, dim", [("hector", 1, 8), ("rbpf", 2, 13)])
def test_front_end_spaces_load_with_their_algorithm(name: str, algorithm: int, dim: int) -> None:
    space = load_space(name)
    assert space.fixed == {"algorithm": algorithm}
    assert space.dim == dim
    assert all(n.startswith(name + ".") or n in ("max_range", "min_range") for n in space.names)


def test_growth_capacities_cover_the_tour_and_the_world() -> None:
    from rangeslam.benchmarks.algorithms import growth_params

    g = growth_params("graph", 13314, 65.3)
    assert g["capacity.max_nodes"] >= 13314 and g["capacity.max_stored_points"] >= 13314 * 360
    h = growth_params("hector", 13314, 65.3)
    assert h["capacity.max_nodes"] >= 13314                      # hector keeps every scan
    assert h["hector.map_size"] % 64 == 0 and h["hector.map_size"] * 0.025 >= 65.3
    r = growth_params("rbpf", 529, 11.6)
    assert r["rbpf.map_size"] % 64 == 0 and r["rbpf.map_size"] * 0.05 >= 11.6
    assert growth_params("rbpf", 13314, 200.0)["rbpf.map_size"] == 2400  # capped: 30 maps of it fit
