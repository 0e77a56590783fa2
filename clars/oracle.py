"""Exact shortest paths on a grid map: breadth-first search with 4-connected moves.

The oracle gives the optimal path length of every evaluation task (the yardstick for APL) and
checks that a map's free space is one connected region. A map is a bool array ``blocked`` of
shape (H, W), True for an obstacle; a cell is a ``(row, col)`` pair, row 0 at the top.

The search is a frontier BFS over whole arrays: each step moves the frontier one cell in the four
directions at once with numpy slicing, so its cost is (path length) x (H*W) vector operations, with
no Python loop over cells. On a 64x64 map that is a few milliseconds.
"""

from __future__ import annotations

import numpy as np

UNREACHABLE = -1


def _grow(frontier: np.ndarray) -> np.ndarray:
    """Cells one up, down, left or right of a cell in ``frontier`` (moves never wrap around)."""
    out = np.zeros_like(frontier)
    out[1:, :] |= frontier[:-1, :]
    out[:-1, :] |= frontier[1:, :]
    out[:, 1:] |= frontier[:, :-1]
    out[:, :-1] |= frontier[:, 1:]
    return out


def _bfs(free: np.ndarray, source: np.ndarray) -> np.ndarray:
    """Distance (int32, -1 where unreachable) from the free cells of mask ``source`` to every cell."""
    dist = np.full(free.shape, UNREACHABLE, dtype=np.int32)
    frontier = source & free
    unseen = free & ~frontier
    d = 0
    while frontier.any():
        dist[frontier] = d
        frontier = _grow(frontier) & unseen
        unseen &= ~frontier
        d += 1
    return dist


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
    r, c = _check_cell(blocked, goal, "goal")
    source = np.zeros_like(blocked)
    source[r, c] = True
    return _bfs(~blocked, source)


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
    free = ~np.asarray(blocked, dtype=bool)
    labels = np.full(free.shape, -1, dtype=np.int32)
    left = free.copy()
    label = 0
    while left.any():
        seed = np.zeros_like(left)
        seed.flat[np.argmax(left)] = True  # argmax of a bool array: the first True, row-major
        region = _bfs(left, seed) >= 0
        labels[region] = label
        left &= ~region
        label += 1
    return labels


def is_connected(blocked: np.ndarray) -> bool:
    """True when the free cells form exactly one 4-connected region (False for no free cell)."""
    labels = components(blocked)
    return labels.max(initial=-1) == 0
