"""Arenas we did not draw (`sim.arenas`, `seeingeye maps generate`): what every map promises,
what each family's character is, and the command line.

Connectivity is checked with scipy.ndimage.label, not the generator's own flood fill.
"""

import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT
from scipy import ndimage

from base.grid import FREE, OBSTACLE
from base.mapfile import parse_map, read_map
from seeingeye.cli import main
from sim.arenas import FAMILIES, generate, protocol_cells
from sim.experiments import GOAL, Row, actor_starts, exploration_starts

SEEDS = range(40)
#: The obstacle share each family keeps to (measured over SEEDS: strips 4–13 %, rooms
#: 16–22 %, scatter 11–20 %). Scatter's is by construction: it stops at the first box that
#: reaches a share drawn from 10–20 %, and a box is at most 9 cells.
SHARES = {"strips": (0.03, 0.16), "rooms": (0.12, 0.26), "scatter": (0.10, 0.20 + 9 / 540)}


def _protocol() -> set[tuple[int, int]]:
    """The protocols' cells, gathered here rather than taken from the module under test."""
    cells = {GOAL}
    for n in range(1, 5):
        cells |= {cell for starts in exploration_starts(n) for cell in starts}
        for starts, actor in actor_starts(n):
            cells |= {*starts, actor}
    return cells


PROTOCOL = _protocol()


@pytest.fixture(scope="module")
def arenas() -> dict[str, list[np.ndarray]]:
    return {family: [generate(family, seed) for seed in SEEDS] for family in FAMILIES}


def longest_run(wall: np.ndarray) -> int:
    """The longest straight run of wall cells in any row or column."""
    best = 0
    for line in [*wall, *wall.T]:
        run = 0
        for cell in line:
            run = run + 1 if cell else 0
            best = max(best, run)
    return best


def thick(wall: np.ndarray) -> bool:
    return bool((wall[:-1, :-1] & wall[1:, :-1] & wall[:-1, 1:] & wall[1:, 1:]).any())


def walled_corridor(grid: np.ndarray, walls: int) -> bool:
    """Two or three rows free from edge to edge, with `walls` wall cells in the row on each side."""
    free = (grid == FREE).all(axis=1)
    count = (grid == OBSTACLE).sum(axis=1)
    return any(
        free[top : top + width].all() and min(count[top - 1], count[top + width]) >= walls
        for width in (2, 3)
        for top in range(1, len(grid) - width)
    )


def test_protocol_cells_are_the_protocols_and_only_for_navlabs_shape():
    assert protocol_cells((20, 27)) == PROTOCOL
    assert len(PROTOCOL) == 69  # columns 2, 3, 25, 26 (1-based) down the sides, and the goal
    assert protocol_cells((20, 28)) == protocol_cells((40, 54)) == set()


@pytest.mark.parametrize("family", FAMILIES)
def test_every_map_is_free_and_obstacle_only_joined_and_keeps_the_protocol_free(family, arenas):
    low, high = SHARES[family]
    for seed, grid in zip(SEEDS, arenas[family], strict=True):
        assert grid.dtype == np.int8 and grid.shape == (20, 27), seed
        assert set(np.unique(grid)) <= {FREE, OBSTACLE}, seed
        assert all(grid[cell] == FREE for cell in PROTOCOL), seed
        _, regions = ndimage.label(grid == FREE)  # 4-connected: the default cross
        assert regions == 1, seed
        assert low <= np.count_nonzero(grid == OBSTACLE) / grid.size <= high, seed


@pytest.mark.parametrize("family", FAMILIES)
def test_a_map_depends_on_its_seed_only_and_seeds_differ(family, arenas):
    assert all(
        np.array_equal(generate(family, seed), grid)
        for seed, grid in zip(SEEDS, arenas[family], strict=True)
    )
    assert len({grid.tobytes() for grid in arenas[family]}) == len(SEEDS)


@pytest.mark.parametrize("family", FAMILIES)
def test_every_protocol_scenario_runs_on_every_map(family, arenas):
    for grid in arenas[family]:
        for n in range(1, 5):
            for row in (Row(n, "C", 30.0), Row(n, "C", actor="MA")):
                for scenario in row.scenarios(grid, "gen"):
                    scenario.check()


def test_scatter_is_boxes_apart(arenas):
    """Every piece of wall (8-connected) is one solid box of at most 3 × 3 cells."""
    for seed, grid in zip(SEEDS, arenas["scatter"], strict=True):
        labels, _ = ndimage.label(grid == OBSTACLE, structure=np.ones((3, 3)))
        for number, box in enumerate(ndimage.find_objects(labels), start=1):
            assert (labels[box] == number).all(), seed
            assert labels[box].shape[0] <= 3 and labels[box].shape[1] <= 3, seed
        assert longest_run(grid == OBSTACLE) <= 3, seed


def test_strips_are_thin_and_lean_on_each_other(arenas):
    """One cell thick, a spine of 6 or more, and an L or T (a wall cell with wall across and
    wall down) where the second strip leans on it."""
    for seed, grid in zip(SEEDS, arenas["strips"], strict=True):
        wall = np.pad(grid == OBSTACLE, 1)
        across = wall[1:-1, :-2] | wall[1:-1, 2:]
        down = wall[:-2, 1:-1] | wall[2:, 1:-1]
        assert not thick(wall), seed
        assert longest_run(wall) >= 6, seed
        assert (wall[1:-1, 1:-1] & across & down).any(), seed


def test_rooms_are_off_a_walled_corridor_between_hallways(arenas):
    """Hallways down both sides, a corridor across with walls along it (a wall loses at most
    2 cells to each room's doorway, and the goal may open one more), thin walls, and the
    rooms' side wall running ≥ 9 cells down one half of the map."""
    for seed, grid in zip(SEEDS, arenas["rooms"], strict=True):
        wall = grid == OBSTACLE
        assert not wall[:, :3].any() and not wall[:, -3:].any(), seed
        assert walled_corridor(grid, walls=8), seed
        assert not thick(wall), seed
        assert longest_run(wall.T[3:5]) >= 9 or longest_run(wall.T[-5:-3]) >= 9, seed


def test_the_families_differ_in_character(arenas):
    """Scatter's longest wall is a box side (≤ 3), the others' at least 6; only rooms have a
    corridor across walled on both sides (a property of rooms that no strips or scatter map
    of these seeds happens to have, checked rather than promised)."""
    assert max(longest_run(g == OBSTACLE) for g in arenas["scatter"]) <= 3
    for family in ("strips", "rooms"):
        assert min(longest_run(g == OBSTACLE) for g in arenas[family]) >= 6
    assert all(walled_corridor(g, walls=8) for g in arenas["rooms"])
    assert not any(walled_corridor(g, walls=8) for g in arenas["strips"] + arenas["scatter"])
    for family in ("strips", "rooms"):
        assert not any(thick(g == OBSTACLE) for g in arenas[family])


@pytest.mark.parametrize("family", FAMILIES)
@pytest.mark.parametrize("shape", [(12, 16), (31, 40), (27, 20)])
def test_other_shapes_are_joined_too(family, shape):
    for seed in range(5):
        grid = generate(family, seed, shape)
        assert grid.shape == shape and set(np.unique(grid)) <= {FREE, OBSTACLE}
        assert ndimage.label(grid == FREE)[1] == 1
        assert np.array_equal(grid, generate(family, seed, shape))


def test_a_pocket_is_filled_and_a_cut_off_protocol_cell_means_drawing_again(monkeypatch):
    """Driven through a stand-in family: the first draw walls in the goal, the second a free
    pocket away from the protocol's cells; one that always walls in the goal is given up."""
    import sim.arenas

    def ring(grid: np.ndarray, centre: tuple[int, int]) -> None:
        r, c = centre
        grid[r - 1 : r + 2, c - 1 : c + 2] = OBSTACLE
        grid[centre] = FREE

    draws = []

    def stand_in(rng, shape, reserved):
        grid = np.zeros(shape, dtype=np.int8)
        ring(grid, GOAL if not draws else (15, 10))
        draws.append(grid.copy())
        return grid

    monkeypatch.setitem(sim.arenas._DRAW, "rooms", stand_in)
    grid = generate("rooms", 0)
    assert len(draws) == 2
    assert grid[15, 10] == OBSTACLE and np.count_nonzero(grid != draws[1]) == 1

    def always(rng, shape, reserved):
        grid = np.zeros(shape, dtype=np.int8)
        ring(grid, GOAL)
        return grid

    monkeypatch.setitem(sim.arenas._DRAW, "rooms", always)
    with pytest.raises(ValueError, match=f"no map in {sim.arenas.DRAWS} draws"):
        generate("rooms", 0)


def test_unknown_families_and_small_shapes_are_refused():
    with pytest.raises(ValueError, match="unknown arena family 'caves'"):
        generate("caves", 0)
    with pytest.raises(ValueError, match="too small"):
        generate("rooms", 0, (11, 27))


def test_the_command_writes_the_map_read_back_equal(tmp_path, capsys):
    out = tmp_path / "rooms-3.txt"
    assert main(["maps", "generate", "--family", "rooms", "--seed", "3", "--out", str(out)]) == 0
    assert np.array_equal(read_map(out), generate("rooms", 3))
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.count("\n") == 1
    assert f"wrote {out}: rooms arena, seed 3, 20 × 27, " in captured.err
    assert "% obstacles" in captured.err


def test_the_command_prints_the_map_without_out():
    argv = ["maps", "generate", "--family", "strips", "--seed", "7"]
    done = subprocess.run(
        [sys.executable, "-m", "seeingeye", *argv],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=120,
    )
    assert done.returncode == 0 and done.stderr == ""
    assert np.array_equal(parse_map(done.stdout), generate("strips", 7))


def test_the_command_takes_a_shape(capsys):
    shape = ["--rows", "30", "--cols", "40"]
    assert main(["maps", "generate", "--family", "scatter", "--seed", "1", *shape]) == 0
    assert np.array_equal(parse_map(capsys.readouterr().out), generate("scatter", 1, (30, 40)))


def test_an_unknown_family_is_argparses_one_line_and_status_2(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["maps", "generate", "--family", "caves", "--seed", "1"])
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert [line for line in err if "error" in line] == [err[-1]]
    assert err[-1].startswith("seeingeye maps: error: argument --family: invalid choice: 'caves'")


def test_a_too_small_shape_is_one_line_and_status_2(capsys):
    assert main(["maps", "generate", "--family", "rooms", "--seed", "1", "--rows", "5"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("seeingeye: error: a 5 × 27 arena is too small")
