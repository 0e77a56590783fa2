"""MovingAI map reader/writer and task files: round trips, tolerance, and clean errors."""

import argparse

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from clars.envs import layouts, mapfile, oracle
from clars.envs.layouts import DEFAULT_SIZE
from clars.envs.mapfile import MapError
from clars.errors import ClarsError

LAYOUT_MAPS = {name: make(layouts.DEFAULT_SIZE) for name, make in layouts.LAYOUTS.items()}


def write(tmp_path, text, name="m.map"):
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return path


@pytest.mark.parametrize("name", list(layouts.LAYOUTS))
def test_round_trip_every_layout(tmp_path, name):
    blocked = LAYOUT_MAPS[name]
    path = tmp_path / f"{name}.map"
    mapfile.write_map(path, blocked)
    assert path.read_text() == mapfile.format_map(blocked)
    back = mapfile.read_map(path)
    assert back.dtype == bool
    np.testing.assert_array_equal(back, blocked)
    # The committed file reads back to the same map as well.
    committed_name, committed = mapfile.load_map(name)
    assert committed_name == name
    np.testing.assert_array_equal(committed, blocked)


def test_format_is_movingai():
    text = mapfile.format_map(np.array([[0, 1, 0]], dtype=bool))
    assert text == "type octile\nheight 1\nwidth 3\nmap\n.@.\n"


def test_reads_standard_movingai_variants(tmp_path):
    # CRLF line ends, trailing spaces and tabs, width before height, every MovingAI terrain
    # character, blank lines after the grid.
    text = "type octile\r\nwidth 4 \r\nheight 3\r\nmap\r\n.GS@\t\r\nT..O  \r\nW...\r\n\r\n\n"
    blocked = mapfile.read_map(write(tmp_path, text))
    expected = [[0, 0, 0, 1], [1, 0, 0, 1], [1, 0, 0, 0]]
    np.testing.assert_array_equal(blocked, np.array(expected, dtype=bool))


def test_no_trailing_newline_and_split_allowed_when_asked(tmp_path):
    path = write(tmp_path, "type octile\nheight 1\nwidth 3\nmap\n.@.")
    np.testing.assert_array_equal(mapfile.read_map(path, require_connected=False), [[False, True, False]])
    with pytest.raises(MapError, match="split into 2 regions"):
        mapfile.read_map(path)


GOOD = "type octile\nheight 2\nwidth 3\nmap\n...\n.@.\n"


@pytest.mark.parametrize(
    "text, line, problem",
    [
        ("", 1, "file ends inside the header"),
        ("type octile\nheight 2\n", 3, "file ends inside the header"),
        (GOOD.replace("type octile", "kind octile"), 1, "expected 'type octile'"),
        (GOOD.replace("height 2", "height two"), 2, "expected 'height H'"),
        (GOOD.replace("height 2", "height 0"), 2, "expected 'height H'"),
        (GOOD.replace("width 3", "height 3"), 3, "expected 'height H'"),
        (GOOD.replace("\nmap\n", "\nmaps\n"), 4, "expected 'map'"),
        (GOOD.replace("height 2", "height 3"), 6, "header says height 3 but the map has 2 rows"),
        (GOOD.replace("width 3", "width 4"), 5, "header says width 4 but the rows have 3 cells"),
        (GOOD.replace(".@.\n", ".@..\n"), 6, "row has 4 cells, the first row has 3"),
        (GOOD.replace(".@.\n", ".x.\n"), 6, "unknown character 'x' in column 2"),
        (GOOD.replace("...\n.@.", "...\n\n.@."), 6, "row has 0 cells"),
    ],
)
def test_errors_name_file_and_line(tmp_path, text, line, problem):
    path = write(tmp_path, text)
    with pytest.raises(MapError) as err:
        mapfile.read_map(path)
    assert str(err.value).startswith(f"{path}:{line}: ")
    assert problem in str(err.value)
    assert isinstance(err.value, ClarsError) and isinstance(err.value, ValueError)


def test_errors_without_a_line(tmp_path):
    with pytest.raises(MapError, match=r"missing\.map: no such file"):
        mapfile.read_map(tmp_path / "missing.map")
    with pytest.raises(MapError, match="cannot read"):
        mapfile.read_map(tmp_path)  # a folder
    with pytest.raises(MapError, match="no free cell"):
        mapfile.read_map(write(tmp_path, "type octile\nheight 1\nwidth 2\nmap\n@T\n"))
    with pytest.raises(MapError, match=r"one\.map: the map has one free cell: a task needs a start and a different"):
        mapfile.read_map(write(tmp_path, "type octile\nheight 1\nwidth 2\nmap\n.T\n", "one.map"))
    split = write(tmp_path, "type octile\nheight 3\nwidth 3\nmap\n.@.\n@@@\n...\n")
    with pytest.raises(MapError, match=r":5: free space is split into 3 regions"):
        mapfile.read_map(split)


@pytest.mark.parametrize(
    "header, line, size",
    [
        ("height 2049\nwidth 2048", 3, "a 2049x2048 map (4196352 cells)"),
        ("width 1000000\nheight 1000000", 3, "a 1000000x1000000 map (1000000000000 cells)"),
        ("height " + "9" * 5000 + "\nwidth 1", 2, "height 99999999999999999999..."),  # past int()'s digit limit
    ],
)
def test_a_map_over_the_size_limit_is_refused_from_its_header(tmp_path, header, line, size):
    # The grid after the header is never looked at: here it is junk, and longer than any file may be.
    junk = "x" * 100 + "\n"
    path = write(tmp_path, f"type octile\n{header}\nmap\n" + junk * (mapfile.MAX_FILE_BYTES // len(junk) + 1))
    with pytest.raises(MapError) as err:
        mapfile.read_map(path)
    assert str(err.value) == f"{path}:{line}: {size} is over the size limit of 4194304 cells (2048x2048)"


def test_the_size_limit_itself_is_allowed(tmp_path):
    # These headers pass; the rows that follow are checked (and are wrong) as usual.
    for header, problem in [("height 2048\nwidth 2048", "header says height 2048 but the map has 1 rows"),
                            ("height 1\nwidth 4194304", "header says width 4194304 but the rows have 1 cells")]:
        with pytest.raises(MapError, match=problem):
            mapfile.read_map(write(tmp_path, f"type octile\n{header}\nmap\n.\n"))


def test_files_longer_than_any_map_or_task_set_are_not_read_to_the_end(tmp_path):
    too_long = "." * (mapfile.MAX_FILE_BYTES + 1)
    with pytest.raises(MapError, match=r"m\.map: file is over 16 MiB, more than a map within the size limit needs"):
        mapfile.read_map(write(tmp_path, GOOD + too_long))
    with pytest.raises(MapError, match=r"t\.csv: file is over 16 MiB, more than a task file needs"):
        mapfile.read_tasks(write(tmp_path, ",".join(mapfile.TASK_COLUMNS) + "\n" + too_long, "t.csv"))


def test_load_map_names_and_paths(tmp_path):
    name, blocked = mapfile.load_map("fishbone")
    assert name == "fishbone" and blocked.shape == (DEFAULT_SIZE, DEFAULT_SIZE)
    path = tmp_path / "mine.map"
    mapfile.write_map(path, np.zeros((2, 2), dtype=bool))
    assert mapfile.load_map(path)[0] == "mine"
    assert mapfile.load_map(str(path))[0] == "mine"
    with pytest.raises(MapError, match=r"no map named 'nope' \(known: .*fishbone"):
        mapfile.load_map("nope")


def test_check_map_cli(tmp_path, capsys):
    path = tmp_path / "ok.map"
    mapfile.write_map(path, LAYOUT_MAPS["fishbone"])
    assert layouts.cli_check_map(argparse.Namespace(path=str(path), write_tasks=None)) == 0
    free = int((~LAYOUT_MAPS["fishbone"]).sum())
    assert capsys.readouterr().out == f"{path}: ok {layouts.DEFAULT_SIZE}x{layouts.DEFAULT_SIZE}, {free} free cells\n"
    with pytest.raises(MapError):
        layouts.cli_check_map(argparse.Namespace(path=str(tmp_path / "absent.map"), write_tasks=None))


# ---------------------------------------------------------------------------------------------
# Tasks.


def test_tasks_round_trip_and_check(tmp_path):
    blocked = LAYOUT_MAPS["rectangular"]
    tasks = layouts.make_tasks(blocked, 25, np.random.default_rng(0))
    path = tmp_path / "t.tasks.csv"
    mapfile.write_tasks(path, tasks)
    assert path.read_text().splitlines()[0] == "start_row,start_col,goal_row,goal_col,optimal_length"
    back = mapfile.read_tasks(path, blocked)
    assert back.dtype == np.int64
    np.testing.assert_array_equal(back, tasks)


@pytest.mark.parametrize(
    "rows, problem",
    [
        (["0,0,0,0,0"], "start and goal are the same cell"),
        (["0,0,0,1,5"], "optimal_length is 5 but the shortest path has 1 moves"),
        (["0,0,0,9,9"], "goal (row 0, col 9) is outside"),
        (["1,1,0,0,2"], "start (row 1, col 1) is an obstacle"),
        (["0,0,1"], "expected 5 non-negative integers"),
        (["0,0,-1,0,1"], "expected 5 non-negative integers"),
    ],
)
def test_task_errors(tmp_path, rows, problem):
    blocked = np.array([[0, 0, 0], [0, 1, 0]], dtype=bool)
    path = write(tmp_path, "\n".join(["start_row,start_col,goal_row,goal_col,optimal_length", *rows]) + "\n")
    with pytest.raises(MapError) as err:
        mapfile.read_tasks(path, blocked)
    assert str(err.value).startswith(f"{path}:2: ") and problem in str(err.value)


def test_task_file_errors(tmp_path):
    with pytest.raises(MapError, match=":1: expected the header"):
        mapfile.read_tasks(write(tmp_path, "a,b\n1,2\n", "t.csv"))
    with pytest.raises(MapError, match="no tasks"):
        mapfile.read_tasks(write(tmp_path, "start_row,start_col,goal_row,goal_col,optimal_length\n", "t.csv"))
    with pytest.raises(MapError, match="no such file"):
        mapfile.read_tasks(tmp_path / "none.csv")


# ---------------------------------------------------------------------------------------------
# Property: a malformed map always gives MapError naming the file, never another exception.

SMALL_MAPS = [np.zeros((1, 1), dtype=bool), np.array([[0, 0, 1], [1, 0, 0]], dtype=bool)]
BASES = list(LAYOUT_MAPS.values()) + SMALL_MAPS
HEADER_JUNK = {
    0: ["", "type", "typ octile", "type octile extra", "octile", "TYPE octile", "type oct-ile"],
    1: ["", "height", "height -3", "height 0", "height x", "height 2.5", "hight 20", "height 20 20", "width 9"],
    2: ["", "width", "width -3", "width 0", "width x", "widht 20", "height 9"],
    3: ["", "maps", "map map", "grid", "."],
}
ALLOWED = set(mapfile.PASSABLE | mapfile.BLOCKED)


@st.composite
def malformed_maps(draw):
    """(text, kind): a valid map's text with one mutation that makes it invalid."""
    blocked = draw(st.sampled_from(BASES))
    h, w = blocked.shape
    lines = mapfile.format_map(blocked).split("\n")[:-1]
    header, rows = lines[:4], [list(row) for row in lines[4:]]
    kind = draw(
        st.sampled_from(["header", "prefix", "counts", "width", "unequal", "char", "blocked", "split", "delete"])
    )
    if kind == "header":
        i = draw(st.integers(0, 3))
        header[i] = draw(st.sampled_from(HEADER_JUNK[i]))
    elif kind == "prefix":  # junk before a header word changes that word
        i = draw(st.integers(0, 3))
        junk = draw(st.text(min_size=1, max_size=5).filter(lambda t: not t[0].isspace() and "\n" not in t))
        header[i] = junk + header[i]
    elif kind == "delete":  # a header line goes missing
        del header[draw(st.integers(0, 3))]
    elif kind == "counts":
        which = draw(st.sampled_from(["height", "width", "more rows", "fewer rows"]))
        if which in ("height", "width"):
            size = h if which == "height" else w
            new = draw(st.integers(1, 100).filter(lambda v: v != size))
            header[1 if which == "height" else 2] = f"{which} {new}"
        elif which == "more rows":
            rows.append(list(draw(st.text(alphabet=".@", min_size=w, max_size=w))))
        else:
            del rows[draw(st.integers(0, h - 1))]
    elif kind == "width":  # every row one cell wider than the header says
        rows = [row + ["."] for row in rows]
    elif kind == "unequal":
        i = draw(st.integers(0, h - 1))
        if draw(st.booleans()) or len(rows[i]) == 1:
            rows[i].append(draw(st.sampled_from(sorted(ALLOWED))))
        else:
            rows[i].pop(draw(st.integers(0, len(rows[i]) - 1)))
    elif kind == "char":
        i, j = draw(st.integers(0, h - 1)), draw(st.integers(0, w - 1))
        rows[i][j] = draw(st.characters(codec="utf-8", exclude_characters=ALLOWED))
    elif kind == "blocked":
        rows = [[draw(st.sampled_from(sorted(mapfile.BLOCKED)))] * w for _ in rows]
    elif kind == "split":
        free = np.argwhere(~blocked)
        if len(free) < 2:
            rows = [["@"] * w for _ in rows]  # too small to split: make it all-blocked instead
        else:
            # Wall in one free cell; some other free cell stays outside its wall.
            r, c = free[draw(st.integers(0, len(free) - 1))]
            walled = blocked.copy()
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                if 0 <= r + dr < h and 0 <= c + dc < w:
                    walled[r + dr, c + dc] = True
            if (~walled).sum() < 2:  # nothing left outside: wall a different shape instead
                walled = blocked.copy()
                walled[:, :] = True
                walled[0, 0] = walled[-1, -1] = False
                if h * w < 3:
                    walled[:, :] = True
            rows = [["@" if b else "." for b in row] for row in walled]
    text = "\n".join(header + ["".join(row) for row in rows]) + "\n"
    return text, kind


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    return tmp_path_factory.mktemp("maps")


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=malformed_maps())
def test_malformed_maps_raise_map_error(scratch, case):
    text, kind = case
    path = scratch / "bad.map"
    path.write_bytes(text.encode("utf-8"))
    with pytest.raises(MapError) as err:
        mapfile.read_map(path)
    assert str(err.value).startswith(f"{path}:"), kind


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    base=st.sampled_from(BASES),
    edits=st.lists(st.tuples(st.integers(0, 10**6), st.binary(min_size=0, max_size=4), st.booleans()), max_size=4),
    raw=st.none() | st.binary(max_size=80),
)
def test_garbage_bytes_never_crash(scratch, base, edits, raw):
    """Random bytes written over or into a valid map: a valid map or MapError, nothing else."""
    data = bytearray(mapfile.format_map(base).encode()) if raw is None else bytearray(raw)
    for pos, chunk, overwrite in edits:
        pos %= len(data) + 1
        data[pos : pos + (len(chunk) if overwrite else 0)] = chunk
    path = scratch / "garbage.map"
    path.write_bytes(bytes(data))
    try:
        blocked = mapfile.read_map(path)
    except MapError as err:
        assert str(err).startswith(f"{path}:")
    else:
        assert blocked.dtype == bool and blocked.ndim == 2 and not blocked.all()
        assert oracle.is_connected(blocked)
