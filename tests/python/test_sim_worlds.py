"""map_server maps: round trip, conventions, bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rangeslam.errors import InputError
from rangeslam.native import shared_data
from rangeslam.sim.worlds import OccupancyGrid, load_map, save_map


def _sample_map() -> OccupancyGrid:
    g = np.zeros((7, 11), dtype=np.int8)
    g[0, :] = 100          # bottom row (lowest y) occupied
    g[:, 10] = -1          # right column unknown
    g[3, 4] = 100
    return OccupancyGrid(g, 0.05, (-1.25, 2.5, 0.0))


def test_round_trip_keeps_grid_resolution_origin(tmp_path: Path) -> None:
    m = _sample_map()
    yaml_path = save_map(m, tmp_path / "map.pgm")
    assert yaml_path == tmp_path / "map.yaml"
    back = load_map(yaml_path)
    np.testing.assert_array_equal(back.grid, m.grid)
    assert back.resolution == pytest.approx(0.05)
    assert back.origin == pytest.approx((-1.25, 2.5, 0.0))


def test_pgm_row_zero_is_the_top_and_values_follow_map_saver(tmp_path: Path) -> None:
    save_map(_sample_map(), tmp_path / "m")
    data = (tmp_path / "m.pgm").read_bytes()
    assert data.startswith(b"P5\n")
    pixels = np.frombuffer(data[-7 * 11:], dtype=np.uint8).reshape(7, 11)
    assert (pixels[-1, :10] == 0).all()       # the occupied lowest-y row is the last image row
    assert (pixels[:, 10] == 205).all()       # unknown
    assert pixels[0, 0] == 254                # free
    assert pixels[7 - 1 - 3, 4] == 0


def test_cell_world_transforms() -> None:
    m = _sample_map()
    centre = m.cell_to_world(np.array([[4.5, 3.5]]))[0]
    assert centre == pytest.approx((-1.25 + 4.5 * 0.05, 2.5 + 3.5 * 0.05))
    assert m.world_to_cell(centre[None, :])[0] == pytest.approx((4.5, 3.5))
    pts = m.occupied_points()
    assert len(pts) == int((m.grid == 100).sum())


def test_ascii_pgm_and_negate(tmp_path: Path) -> None:
    (tmp_path / "a.pgm").write_text("P2\n# c\n3 2\n255\n0 254 205\n254 254 0\n")
    (tmp_path / "a.yaml").write_text("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n")
    m = load_map(tmp_path / "a.yaml")
    np.testing.assert_array_equal(m.grid, [[0, 0, 100], [100, 0, -1]])
    (tmp_path / "b.yaml").write_text("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n")
    neg = load_map(tmp_path / "b.yaml")
    assert neg.grid[1, 0] == 0 and neg.grid[0, 1] == 100


def test_missing_file_and_keys_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="not found"):
        load_map(tmp_path / "nope.yaml")
    (tmp_path / "k.yaml").write_text("image: k.pgm\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="missing key.*resolution"):
        load_map(tmp_path / "k.yaml")
    (tmp_path / "i.yaml").write_text("image: none.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="image not found"):
        load_map(tmp_path / "i.yaml")
    (tmp_path / "t.pgm").write_bytes(b"P5\n10 10\n255\n" + bytes(5))
    (tmp_path / "t.yaml").write_text("image: t.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")
    with pytest.raises(InputError, match="truncated"):
        load_map(tmp_path / "t.yaml")


def test_shared_world_loads() -> None:
    path = shared_data() / "worlds" / "small_house.yaml"
    if not path.exists():
        pytest.skip(f"shared data not present at {path}")
    m = load_map(path)
    assert m.grid.shape == (500, 500)
    assert m.origin == pytest.approx((-12.5, -12.5, 0.0))
    assert (m.grid == 100).sum() == 3442 and (m.grid == -1).sum() == 183537
