"""BFS oracle against brute force (Floyd-Warshall relaxation) on small random maps."""

import numpy as np
import pytest

from clars.envs import oracle

MOVES = ((-1, 0), (1, 0), (0, -1), (0, 1))


def floyd_warshall(blocked: np.ndarray) -> np.ndarray:
    """All-pairs shortest move counts between cells (inf where no path), the slow obvious way."""
    h, w = blocked.shape
    n = h * w
    d = np.full((n, n), np.inf)
    for r in range(h):
        for c in range(w):
            if blocked[r, c]:
                continue
            d[r * w + c, r * w + c] = 0
            for dr, dc in MOVES:
                rr, cc = r + dr, c + dc
                if 0 <= rr < h and 0 <= cc < w and not blocked[rr, cc]:
                    d[r * w + c, rr * w + cc] = 1
    for k in range(n):
        d = np.minimum(d, d[:, k : k + 1] + d[k : k + 1, :])
    return d


def random_maps(count=60, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        h, w = rng.integers(1, 8, size=2)
        yield rng.random((h, w)) < rng.uniform(0.0, 0.6)


@pytest.mark.parametrize("blocked", list(random_maps()))
def test_bfs_matches_floyd_warshall(blocked):
    h, w = blocked.shape
    truth = floyd_warshall(blocked)
    for gr in range(h):
        for gc in range(w):
            field = oracle.distance_field(blocked, (gr, gc))
            assert field.dtype == np.int32 and field.shape == (h, w)
            expected = truth[:, gr * w + gc].reshape(h, w)
            expected = np.where(np.isinf(expected), -1, expected)
            if blocked[gr, gc]:
                expected[:] = -1  # nothing reaches an obstacle
            np.testing.assert_array_equal(field, expected)
    sr, sc, gr, gc = 0, 0, h - 1, w - 1
    want = truth[sr * w + sc, gr * w + gc]
    assert oracle.shortest_path_length(blocked, (sr, sc), (gr, gc)) == (-1 if np.isinf(want) else int(want))


@pytest.mark.parametrize("blocked", list(random_maps(seed=1)))
def test_components_match_reachability(blocked):
    labels = oracle.components(blocked)
    assert labels.dtype == np.int32
    np.testing.assert_array_equal(labels < 0, blocked)
    reach = np.isfinite(floyd_warshall(blocked))
    flat = labels.ravel()
    free = flat >= 0
    same = flat[:, None] == flat[None, :]
    np.testing.assert_array_equal(same[np.ix_(free, free)], reach[np.ix_(free, free)])
    # Labels are 0..K-1, numbered by each region's first cell in row-major order.
    firsts = [np.flatnonzero(flat == k)[0] for k in range(flat.max() + 1)]
    assert firsts == sorted(firsts)
    assert oracle.is_connected(blocked) == (flat.max() == 0)


def test_simple_cases():
    wall = np.array([[0, 1, 0], [0, 1, 0], [0, 0, 0]], dtype=bool)
    assert oracle.shortest_path_length(wall, (0, 0), (0, 2)) == 6
    assert oracle.shortest_path_length(wall, (0, 0), (0, 0)) == 0
    assert oracle.shortest_path_length(wall, (0, 1), (0, 2)) == -1  # start on an obstacle
    split = np.array([[0, 1, 0]], dtype=bool)
    assert oracle.shortest_path_length(split, (0, 0), (0, 2)) == -1
    assert not oracle.is_connected(split)
    assert not oracle.is_connected(np.ones((2, 2), dtype=bool))  # no free cell at all
    assert oracle.is_connected(np.zeros((1, 1), dtype=bool))
    np.testing.assert_array_equal(oracle.components(split), [[0, -1, 1]])


def test_off_map_cells_are_rejected():
    with pytest.raises(ValueError, match="outside"):
        oracle.distance_field(np.zeros((3, 3), dtype=bool), (3, 0))
    with pytest.raises(ValueError, match="outside"):
        oracle.shortest_path_length(np.zeros((3, 3), dtype=bool), (0, -1), (0, 0))


def test_large_open_map():
    """64x64: the distance on an open grid is the Manhattan distance."""
    field = oracle.distance_field(np.zeros((64, 64), dtype=bool), (10, 20))
    rows, cols = np.indices((64, 64))
    np.testing.assert_array_equal(field, np.abs(rows - 10) + np.abs(cols - 20))


def relaxed_distances(blocked: np.ndarray, goal) -> np.ndarray:
    """Distances to ``goal`` (-1 where unreachable) by relaxing every free cell to its nearest
    neighbour + 1 until nothing changes: slow (path length x H*W), but obviously right."""
    h, w = blocked.shape
    far = h * w  # longer than any path
    free = np.zeros((h + 2, w + 2), dtype=bool)  # a blocked border, so np.roll's wrap-around brings in only `far`
    free[1:-1, 1:-1] = ~blocked
    dist = np.full(free.shape, far)
    if free[goal[0] + 1, goal[1] + 1]:
        dist[goal[0] + 1, goal[1] + 1] = 0
    while True:
        near = np.minimum.reduce([np.roll(dist, shift, axis) for shift in (1, -1) for axis in (0, 1)]) + 1
        relaxed = np.where(free, np.minimum(dist, near), far)
        if np.array_equal(relaxed, dist):
            return np.where(dist[1:-1, 1:-1] >= far, -1, dist[1:-1, 1:-1])
        dist = relaxed


def serpentine(h: int, w: int) -> np.ndarray:
    """Free even rows joined by one gap in each wall row, at alternate ends: a single corridor."""
    blocked = np.zeros((h, w), dtype=bool)
    blocked[1::2] = True
    blocked[1::4, w - 1] = False
    blocked[3::4, 0] = False
    return blocked


def larger_maps(seed=2):
    """Random maps up to 40x40 (many regions at high density) and corridors with long paths."""
    rng = np.random.default_rng(seed)
    for density in (0.0, 0.2, 0.35, 0.5, 0.65):
        yield rng.random(tuple(rng.integers(20, 41, size=2))) < density
    yield serpentine(41, 7)
    yield serpentine(9, 30).T


@pytest.mark.parametrize("blocked", list(larger_maps()))
def test_bfs_matches_relaxation_on_larger_maps(blocked):
    rng = np.random.default_rng(3)
    free = np.argwhere(~blocked)
    for goal in [tuple(free[0]), *map(tuple, free[rng.integers(len(free), size=3)])]:
        np.testing.assert_array_equal(oracle.distance_field(blocked, goal), relaxed_distances(blocked, goal))
    labels = oracle.components(blocked)
    np.testing.assert_array_equal(labels < 0, blocked)
    for label in range(labels.max() + 1):  # each region: exactly what its first cell reaches
        first = tuple(np.argwhere(labels == label)[0])
        np.testing.assert_array_equal(labels == label, relaxed_distances(blocked, first) >= 0)
        assert label == 0 or first > tuple(np.argwhere(labels == label - 1)[0])


def test_long_maps_exactly():
    """Maps far longer than wide, where the path is long (a whole-grid frontier BFS took minutes
    on these): an open 40000x16 map and a 4001x16 single corridor, against closed forms."""
    h, w = 40_000, 16
    field = oracle.distance_field(np.zeros((h, w), dtype=bool), (0, 0))
    rows, cols = np.indices((h, w))
    np.testing.assert_array_equal(field, rows + cols)
    assert not oracle.components(np.zeros((h, w), dtype=bool)).any()

    snake = serpentine(4001, w)
    field = oracle.distance_field(snake, (0, 0))
    k, c = np.indices((2001, w))  # free row 2k: k laps of w + 1 moves, then along the row, alternately
    np.testing.assert_array_equal(field[::2], k * (w + 1) + np.where(k % 2 == 0, c, w - 1 - c))
    np.testing.assert_array_equal(field[1::4, w - 1], np.arange(1000) * 2 * (w + 1) + w)
    assert oracle.is_connected(snake)
