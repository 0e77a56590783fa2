"""Exact shortest paths on a grid map: breadth-first search with 4-connected moves.

The oracle gives the optimal path length of every evaluation task (the yardstick of SPL) and
checks that a map's free space is one connected region. A map is a bool array ``blocked`` of
shape (H, W), True for an obstacle; a cell is a ``(row, col)`` pair, row 0 at the top.

The search is a queue-based BFS in which every cell enters the queue at most once, so it costs
O(H*W) whatever the map's shape: a long corridor or a serpentine maze costs no more per cell than
an open room. (A whole-grid frontier moved one step at a time with numpy costs path length x H*W,
quadratic on a long map.) It runs over a flat copy of the grid with a one-cell blocked border, so
a cell's four neighbours are at fixed offsets and no move needs a bounds check. A 1024x1024 open
map takes about a second.
"""

from __future__ import annotations

from array import array

import numpy as np

UNREACHABLE = -1


def _bordered(free: np.ndarray) -> tuple[bytearray, int]:
    """``free`` flattened with a one-cell blocked border (1 = free), and the bordered row length."""
    h, w = free.shape
    grid = np.zeros((h + 2, w + 2), dtype=np.uint8)
    grid[1:-1, 1:-1] = free
    return bytearray(grid.tobytes()), w + 2


def _bordered_index(cell: tuple[int, int], row_length: int) -> int:
    r, c = cell
    return (r + 1) * row_length + c + 1


def _unbordered(values: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Per-cell ``values`` of the bordered grid as int32 of ``shape``, the border dropped."""
    h, w = shape
    return np.asarray(values, dtype=np.int32).reshape(h + 2, w + 2)[1:-1, 1:-1].copy()


def _flood(open_cells: bytearray, row_length: int, source: int, dist: array, order: array) -> int:
    """BFS from bordered cell ``source`` over the cells marked 1 in ``open_cells``: write each
    reached cell's move count into ``dist``, clear its mark and append it to ``order``. Return the
    number of cells reached (0 when ``source`` is not open)."""
    if not open_cells[source]:
        return 0
    first = len(order)
    open_cells[source] = 0
    dist[source] = 0
    order.append(source)  # order doubles as the queue: order[i:] is still to be expanded
    steps = (-row_length, row_length, -1, 1)
    i = first
    while i < len(order):
        cell = order[i]
        i += 1
        d = dist[cell] + 1
        for step in steps:
            near = cell + step
            if open_cells[near]:
                open_cells[near] = 0
                dist[near] = d
                order.append(near)
    return len(order) - first


def _search_space(blocked: np.ndarray) -> tuple[bytearray, int, array, array]:
    """What `_flood` works on: the bordered free cells, the row length, distances (all -1) and an
    empty visit order. Compact typed arrays, not lists: a 2048x2048 map would need ~300 MB more."""
    open_cells, row_length = _bordered(~blocked)
    return open_cells, row_length, array("i", [UNREACHABLE]) * len(open_cells), array("q")


def _check_cell(blocked: np.ndarray, cell, what: str) -> tuple[int, int]:
    """Return ``cell`` as a pair of ints; raise ValueError if it lies off the map."""
    r, c = (int(x) for x in cell)
    h, w = blocked.shape
    if not (0 <= r < h and 0 <= c < w):
        raise ValueError(f"{what} {(r, c)} is outside the {h}x{w} map")
    return r, c


def distance_field(blocked: np.ndarray, goal) -> np.ndarray:
    """Shortest number of moves from every cell to ``goal``, as int32 of shape (H, W).

    Blocked cells, cells that cannot reach the goal, and every cell when the goal itself is
    blocked, hold -1. Moves are symmetric, so this is also the distance *from* the goal.
    """
    blocked = np.asarray(blocked, dtype=bool)
    goal = _check_cell(blocked, goal, "goal")
    open_cells, row_length, dist, order = _search_space(blocked)
    _flood(open_cells, row_length, _bordered_index(goal, row_length), dist, order)
    return _unbordered(np.frombuffer(dist, dtype=np.int32), blocked.shape)


def shortest_path_length(blocked: np.ndarray, start, goal) -> int:
    """Fewest moves from ``start`` to ``goal`` (0 when equal), or -1 if there is no path."""
    blocked = np.asarray(blocked, dtype=bool)
    r, c = _check_cell(blocked, start, "start")
    return int(distance_field(blocked, goal)[r, c])


def components(blocked: np.ndarray) -> np.ndarray:
    """Label the 4-connected regions of free space: int32 (H, W), -1 on obstacles.

    Labels are 0, 1, 2, ... in the row-major order of each region's first cell, so the labelling
    of a map is unique.
    """
    blocked = np.asarray(blocked, dtype=bool)
    open_cells, row_length, dist, order = _search_space(blocked)
    sizes = []
    # Bordered indices run in row-major order, so the first cell still open is the next region's first.
    for seed in np.flatnonzero(np.frombuffer(open_cells, dtype=np.uint8)).tolist():
        if reached := _flood(open_cells, row_length, seed, dist, order):
            sizes.append(reached)
    labels = np.full(len(open_cells), -1, dtype=np.int32)
    labels[np.frombuffer(order, dtype=np.int64)] = np.repeat(np.arange(len(sizes), dtype=np.int32), sizes)
    return _unbordered(labels, blocked.shape)


def is_connected(blocked: np.ndarray) -> bool:
    """True when the free cells form exactly one 4-connected region (False for no free cell)."""
    labels = components(blocked)
    return labels.max(initial=-1) == 0
