import numpy as np
import pytest
from conftest import grid

from base.errors import InputError
from base.grid import (
    FREE,
    UNKNOWN,
    cell_label,
    cells_of,
    explored_percent,
    frontier_mask,
    moves_of,
    parse_cell,
    parse_cells,
    redundancy_percent,
    sense,
    unknown_neighbours,
)


def test_cells_are_one_based_outside_and_zero_based_inside():
    assert parse_cell("9,15") == (8, 14)
    assert parse_cell(" 1, 1 ") == (0, 0)
    assert parse_cells("1,2;3,4;") == [(0, 1), (2, 3)]
    assert cell_label((8, 14)) == "⟨9, 15⟩"


@pytest.mark.parametrize("bad", ["9", "a,b", "1,2,3", "", "1.5,2", "--5,3", "²,3", "2,²"])
def test_bad_cell_labels_are_input_errors(bad):
    with pytest.raises(InputError, match="K,J"):
        parse_cell(bad)


def test_unknown_neighbours_counts_the_three_by_three_block_itself_included():
    known = grid("""
        ???
        ?..
        ?.#
    """)
    count = unknown_neighbours(known)
    assert count.tolist() == [[3, 4, 2], [4, 5, 2], [2, 2, 0]]


def test_frontier_is_free_cells_with_an_unknown_neighbour():
    known = grid("""
        ....?
        .....
        #....
    """)
    assert np.argwhere(frontier_mask(known)).tolist() == [[0, 3], [1, 3], [1, 4]]


def test_sense_reveals_sv_and_counts_only_new_cells():
    truth = grid("""
        .#..
        ....
        ..#.
    """)
    known = np.full(truth.shape, UNKNOWN, dtype=np.int8)
    assert sense(known, truth, (0, 0)) == 4  # a corner sees 2 × 2
    assert sense(known, truth, (1, 1)) == 5  # 9 cells, 4 already known
    assert (known[:, :3] == truth[:, :3]).all()
    assert (known[:, 3] == UNKNOWN).all()
    assert known[0, 0] == FREE


def test_metrics_eta_and_gamma():
    known = np.full((4, 5), UNKNOWN, dtype=np.int8)
    known[0, :2] = FREE
    assert explored_percent(known) == pytest.approx(10.0)
    assert redundancy_percent(1, 0, 3) == 0.0  # γ(1) = 0 by definition
    assert redundancy_percent(2, 9, 3) == pytest.approx(0.0)
    assert redundancy_percent(2, 3, 3) == pytest.approx(100 * (1 - 3 / 9))
    assert redundancy_percent(5, 0, 2) == pytest.approx(100.0)


def test_a_path_told_as_moves_walks_back_to_the_same_cells_and_bad_moves_are_refused():
    path = [(2, 2), (1, 2), (1, 3), (2, 3), (2, 2), (2, 1)]
    assert moves_of(path) == "URDLL"
    assert cells_of((2, 2), "URDLL", (4, 4)) == path
    assert cells_of((2, 2), "", (4, 4)) == [(2, 2)]
    assert cells_of((2, 2), "UX", (4, 4)) is None  # no such move
    assert cells_of((0, 0), "U", (4, 4)) is None  # off the map
    assert cells_of((3, 3), "DR", (4, 4)) is None
