import numpy as np
import pytest
from conftest import MAPS
from scipy.ndimage import label

from base.errors import MapError
from base.grid import FREE, OBSTACLE, UNKNOWN
from base.mapfile import format_map, parse_map, read_map


def test_round_trip_of_every_character():
    text = "#.?\n..#\n"
    grid = parse_map(text)
    assert grid.tolist() == [[OBSTACLE, FREE, UNKNOWN], [FREE, FREE, OBSTACLE]]
    assert format_map(grid) == ["#.?", "..#"]


def test_crlf_and_trailing_blank_lines_are_accepted():
    assert parse_map("..\r\n.#\r\n\n\n").shape == (2, 2)


@pytest.mark.parametrize(
    ("text", "line", "reason"),
    [
        ("...\n..\n...\n", 2, "row has 2 columns, the first row has 3"),
        ("..\n\n..\n", 2, "empty row inside the map"),
        ("..\n.x\n", 2, "column 2: unknown character 'x'"),
        ("..\x0c\n..\n", 1, "column 3: unknown character '\\x0c'"),
        (".\x0c\n..\n", 1, "column 2: unknown character '\\x0c'"),
        ("", None, "the map is empty"),
        ("\n\n", None, "the map is empty"),
    ],
)
def test_bad_maps_name_the_file_and_line(text, line, reason, tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(MapError) as err:
        read_map(path)
    assert err.value.line == line
    assert reason in str(err.value)
    where = f"{path}:{line}" if line else str(path)
    assert str(err.value).startswith(where + ": ")


def test_a_missing_file_is_a_map_error(tmp_path):
    with pytest.raises(MapError, match="cannot read: No such file"):
        read_map(tmp_path / "nope.txt")


SHIPPED = {
    "navlab.txt": (20, 27),
    "navlab-half.txt": (20, 13),
    "navlab-double.txt": (40, 27),
    "open.txt": (20, 27),
    "office.txt": (20, 27),
}


@pytest.mark.parametrize(("name", "shape"), SHIPPED.items())
def test_shipped_maps_have_their_sizes_and_one_connected_free_space(name, shape):
    grid = read_map(MAPS / name)
    assert grid.shape == shape
    assert not (grid == UNKNOWN).any()
    _, parts = label(grid == FREE)
    assert parts == 1


@pytest.mark.parametrize("name", ["navlab.txt", "navlab-double.txt", "open.txt"])
def test_the_papers_start_columns_and_goal_are_free(name):
    grid = read_map(MAPS / name)
    rows = grid.shape[0]
    for col in (1, 2, 24, 25):  # columns 2, 3, 25, 26
        assert (grid[1 : rows - 1, col] == FREE).all(), col
    assert grid[8, 14] == FREE  # ⟨9, 15⟩


def test_navlab_is_a_maze_of_thin_strips():
    grid = read_map(MAPS / "navlab.txt")
    block = grid[:-1, :-1] + grid[1:, :-1] + grid[:-1, 1:] + grid[1:, 1:]
    assert not (block == 4 * OBSTACLE).any()  # no 2 × 2 obstacle anywhere
    assert 0.10 < np.mean(grid == OBSTACLE) < 0.20
