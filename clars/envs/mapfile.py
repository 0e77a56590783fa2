"""Map files in the MovingAI format, and the task sets that go with them.

A map file (https://movingai.com/benchmarks/formats.html) is four header lines and the grid::

    type octile
    height 20
    width 20
    map
    ....@@.@@.@@....
    ...

Passable cells are ``.``, ``G`` and ``S``; ``@``, ``O``, ``T`` and ``W`` are obstacles (this
project has no terrain costs, so MovingAI's swamp ``S`` counts as ground and its water ``W`` as an
obstacle). The reader accepts any standard MovingAI map: CRLF line ends, trailing whitespace,
``height``/``width`` in either order and blank lines after the grid. Whatever else is wrong makes
:class:`MapError` name the file, the line and the problem, because a map that loads "almost right"
would silently change every result computed on it.

A map may have at most ``MAX_CELLS`` = 2048 x 2048 cells: four times a 1024x1024 map, the size of
MovingAI's largest street maps, so every standard map loads, and checking the largest allowed map
takes seconds, not minutes (the reader and the BFS are linear in the cells: ~6 s on one busy core).
A header over the limit is refused before the grid is read, and no map or task file is read past
``MAX_FILE_BYTES``.

A task file is CSV with the header ``start_row,start_col,goal_row,goal_col,optimal_length``, one
task per line, ``optimal_length`` being the BFS distance from start to goal.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from clars.envs import oracle
from clars.errors import ClarsError
from clars.io import atomic_write

# A wheel ships the layouts inside the package (pyproject.toml puts maps/ at clars/maps); a clone
# or an editable install reads the repository's maps/.
_PACKAGED_MAPS = Path(__file__).resolve().parents[1] / "maps"
MAPS_DIR = _PACKAGED_MAPS if _PACKAGED_MAPS.is_dir() else Path(__file__).resolve().parents[2] / "maps"
MAX_SIDE = 2048
MAX_CELLS = MAX_SIDE * MAX_SIDE
# Room for any map within MAX_CELLS, even one a cell wide with CRLF line ends (3 bytes a cell).
MAX_FILE_BYTES = 4 * MAX_CELLS
PASSABLE = frozenset(".GS")
BLOCKED = frozenset("@OTW")
TASK_COLUMNS = ("start_row", "start_col", "goal_row", "goal_col", "optimal_length")
HEADER_LINES = 4  # type, height, width, map: grid row r is on line r + 5


class MapError(ClarsError):
    """A map or task file that cannot be used; the message is ``"<path>:<line>: <problem>"``."""


def _fail(path, line: int | None, problem: str) -> MapError:
    where = f"{path}:{line}" if line is not None else f"{path}"
    return MapError(f"{where}: {problem}")


def _read_lines(path) -> tuple[list[str], bool]:
    """The lines of the file's first MAX_FILE_BYTES without line ends or trailing whitespace, and
    whether the file goes on past them."""
    try:
        with open(path, "rb") as file:
            data = file.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        raise _fail(path, None, "no such file") from None
    except OSError as e:
        raise _fail(path, None, f"cannot read: {e.strerror or e}") from None
    # surrogateescape turns a byte that is not UTF-8 into a lone surrogate instead of raising
    # UnicodeDecodeError, so it is reported as an unknown character on its own line. Split on
    # "\n" only: str.splitlines would also split on \x0b, \x1c, \u2028, ... and shift every line
    # number after them.
    lines = data[:MAX_FILE_BYTES].decode("utf-8", "surrogateescape").split("\n")
    return [line.rstrip() for line in lines], len(data) > MAX_FILE_BYTES


def _too_long(path, what: str) -> MapError:
    return _fail(path, None, f"file is over {MAX_FILE_BYTES >> 20} MiB, more than {what} needs")


def _over_limit(path, line: int, size: str) -> MapError:
    return _fail(path, line, f"{size} is over the size limit of {MAX_CELLS} cells ({MAX_SIDE}x{MAX_SIDE})")


def _parse_header(path, lines: list[str]) -> tuple[int, int]:
    """Check the four header lines, the size limit included; return (height, width)."""
    if len(lines) < HEADER_LINES:
        raise _fail(path, len(lines), "file ends inside the header (need type, height, width, map)")
    words = lines[0].split()
    if len(words) != 2 or words[0] != "type" or not (words[1].isascii() and words[1].isalnum()):
        raise _fail(path, 1, f"expected 'type octile', found {lines[0][:40]!r}")
    sizes = {}
    for lineno in (2, 3):
        words = lines[lineno - 1].split()
        ok = len(words) == 2 and words[0] in ("height", "width") and words[0] not in sizes
        digits = words[1].lstrip("0") if ok and words[1].isascii() and words[1].isdigit() else ""
        if not digits:
            raise _fail(path, lineno, f"expected 'height H' and 'width W' (H, W > 0), found {lines[lineno - 1][:40]!r}")
        if len(digits) > len(str(MAX_CELLS)):  # over the limit whatever the other side (and too long for int())
            raise _over_limit(path, lineno, f"{words[0]} {digits[:20]}{'...' if len(digits) > 20 else ''}")
        sizes[words[0]] = int(digits)
    height, width = sizes["height"], sizes["width"]
    if height * width > MAX_CELLS:
        raise _over_limit(path, 3, f"a {height}x{width} map ({height * width} cells)")
    if lines[3].strip() != "map":
        raise _fail(path, 4, f"expected 'map', found {lines[3][:40]!r}")
    return height, width


def read_map(path, require_connected: bool = True) -> np.ndarray:
    """Read a MovingAI map; return ``blocked``, a bool array (H, W), True for an obstacle.

    Raises MapError for: a missing or unreadable file, a wrong header, a map over the size limit
    (``MAX_CELLS``, or a file over ``MAX_FILE_BYTES``), a row count or row width that does not match
    the header, rows of unequal length, an unknown character, a map with fewer than two free cells and, when
    ``require_connected``, free space split into several regions (a task between two regions would
    have no solution).
    """
    lines, too_long = _read_lines(path)
    height, width = _parse_header(path, lines)
    if too_long:
        raise _too_long(path, "a map within the size limit")
    rows = lines[HEADER_LINES:]
    while rows and rows[-1] == "":
        rows.pop()
    for i, row in enumerate(rows):
        bad = next((ch for ch in row if ch not in PASSABLE and ch not in BLOCKED), None)
        if bad is not None:
            col = row.index(bad)
            raise _fail(path, HEADER_LINES + 1 + i, f"unknown character {bad!r} in column {col + 1}")
    for i, row in enumerate(rows):
        if len(row) != len(rows[0]):
            raise _fail(path, HEADER_LINES + 1 + i, f"row has {len(row)} cells, the first row has {len(rows[0])}")
    if len(rows) != height:
        line = HEADER_LINES + len(rows) if rows else HEADER_LINES
        raise _fail(path, line, f"header says height {height} but the map has {len(rows)} rows")
    if len(rows[0]) != width:
        raise _fail(path, HEADER_LINES + 1, f"header says width {width} but the rows have {len(rows[0])} cells")
    blocked = np.array([[ch in BLOCKED for ch in row] for row in rows], dtype=bool)
    if blocked.all():
        raise _fail(path, None, "the map has no free cell")
    if (~blocked).sum() == 1:
        raise _fail(path, None, "the map has one free cell: a task needs a start and a different goal")
    if require_connected:
        labels = oracle.components(blocked)
        if labels.max() > 0:
            r, c = (int(x) for x in np.argwhere(labels == 1)[0])
            r0, c0 = (int(x) for x in np.argwhere(labels == 0)[0])
            raise _fail(
                path,
                HEADER_LINES + 1 + r,
                f"free space is split into {labels.max() + 1} regions: "
                f"cell (row {r}, col {c}) cannot reach cell (row {r0}, col {c0})",
            )
    return blocked


def format_map(blocked: np.ndarray) -> str:
    """The exact MovingAI text for ``blocked`` ('.' free, '@' obstacle), ending in a newline."""
    blocked = np.asarray(blocked, dtype=bool)
    h, w = blocked.shape
    rows = ["".join("@" if b else "." for b in row) for row in blocked]
    return "\n".join(["type octile", f"height {h}", f"width {w}", "map", *rows]) + "\n"


def write_map(path, blocked: np.ndarray) -> None:
    """Write ``blocked`` as a MovingAI map file, atomically."""
    atomic_write(path, format_map(blocked))


def map_path(name_or_path, maps_dir=MAPS_DIR) -> Path:
    """The file for a layout name (``"fishbone"`` -> maps/fishbone.map) or a path.

    Anything containing a path separator or ending in ``.map`` is a path.
    """
    text = os.fspath(name_or_path)
    if "/" in text or os.sep in text or text.endswith(".map"):
        return Path(text)
    return Path(maps_dir) / f"{text}.map"


def tasks_path(path) -> Path:
    """A map's own fixed task set: ``<map without .map>.tasks.csv`` beside it."""
    path = Path(path)
    stem = path.name[: -len(".map")] if path.name.endswith(".map") else path.name
    return path.with_name(f"{stem}.tasks.csv")


def load_map(name_or_path, maps_dir=MAPS_DIR) -> tuple[str, np.ndarray]:
    """Return ``(name, blocked)`` for a layout name or a path (see `map_path`); a path's name is
    the file's stem."""
    path = map_path(name_or_path, maps_dir)
    if path.parent == Path(maps_dir) and not path.exists() and os.fspath(name_or_path) == path.stem:
        known = sorted(p.stem for p in Path(maps_dir).glob("*.map"))
        raise _fail(path, None, f"no map named {path.stem!r} (known: {', '.join(known) or 'none'})")
    return path.stem, read_map(path)


def read_tasks(path, blocked: np.ndarray | None = None) -> np.ndarray:
    """Read a task CSV; return int64 (N, 5): start_row, start_col, goal_row, goal_col, optimal_length.

    With ``blocked`` given, also check each task against the map: cells on the map and free,
    start != goal, and optimal_length equal to the BFS distance.
    """
    lines, too_long = _read_lines(path)
    if too_long:
        raise _too_long(path, "a task file")
    while lines and lines[-1] == "":
        lines.pop()
    if not lines or lines[0] != ",".join(TASK_COLUMNS):
        raise _fail(path, 1, f"expected the header {','.join(TASK_COLUMNS)!r}")
    tasks = []
    for lineno, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != len(TASK_COLUMNS) or not all(f.isascii() and f.isdigit() for f in fields):
            raise _fail(path, lineno, f"expected {len(TASK_COLUMNS)} non-negative integers, found {line[:60]!r}")
        tasks.append([int(f) for f in fields])
    if not tasks:
        raise _fail(path, None, "no tasks")
    tasks = np.array(tasks, dtype=np.int64)
    if blocked is not None:
        _check_tasks(path, tasks, np.asarray(blocked, dtype=bool))
    return tasks


def _check_tasks(path, tasks: np.ndarray, blocked: np.ndarray) -> None:
    h, w = blocked.shape
    fields = {}  # goal -> distance field, computed once per distinct goal
    for i, (sr, sc, gr, gc, length) in enumerate(tasks.tolist()):
        lineno = i + 2
        for what, r, c in (("start", sr, sc), ("goal", gr, gc)):
            if not (r < h and c < w):
                raise _fail(path, lineno, f"{what} (row {r}, col {c}) is outside the {h}x{w} map")
            if blocked[r, c]:
                raise _fail(path, lineno, f"{what} (row {r}, col {c}) is an obstacle")
        if (sr, sc) == (gr, gc):
            raise _fail(path, lineno, "start and goal are the same cell")
        if (gr, gc) not in fields:
            fields[gr, gc] = oracle.distance_field(blocked, (gr, gc))
        true_length = int(fields[gr, gc][sr, sc])
        if true_length != length:
            raise _fail(path, lineno, f"optimal_length is {length} but the shortest path has {true_length} moves")


def format_tasks(tasks: np.ndarray) -> str:
    """The exact CSV text for ``tasks`` (N, 5), header included, ending in a newline."""
    tasks = np.asarray(tasks, dtype=np.int64)
    if tasks.ndim != 2 or tasks.shape[1] != len(TASK_COLUMNS):
        raise ValueError(f"tasks must have shape (N, {len(TASK_COLUMNS)}), got {tasks.shape}")
    lines = [",".join(TASK_COLUMNS)] + [",".join(str(v) for v in row) for row in tasks.tolist()]
    return "\n".join(lines) + "\n"


def write_tasks(path, tasks: np.ndarray) -> None:
    """Write a task CSV atomically."""
    atomic_write(path, format_tasks(tasks))
