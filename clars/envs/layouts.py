"""The eight warehouse layouts, rasterized on an n x n grid, and their fixed evaluation task sets.

The paper (Section 4) trains on three layouts "following the design in [25]" and tests on five
unseen ones "following the setup in [26]", but gives neither drawings nor sizes, and the text we
have lacks its reference list; we take [25] to be Gue & Meller and [26] Öztürkoğlu, Gue & Meller
(below), the designs whose names the paper uses. We rasterize their published aisle geometry:
racks are obstacle cells two cells thick, aisles are free cells one cell wide (two for the
sparse rectangular layout and the chevron's central aisle), and the pickup-and-deposit (P&D)
point that these designs are built around sits at the bottom centre. Every layout but the
diagonal one is mirror symmetric about the vertical centre line. Diagonal aisles become
4-connected staircases, since the agent moves only up, down, left and right.

Training curriculum, after K. R. Gue and R. D. Meller, "Aisle configurations for unit-load
warehouses", IIE Transactions 41(3), 2009 (the traditional design, Flying-V and Fishbone):

- ``blank``: no obstacles (curriculum stage 1).
- ``rectangular``: the traditional design: parallel vertical racks with aisles between them and
  cross aisles along the front (bottom) and the back (top). Aisles are two cells wide here, so
  the obstacles are "regularly distributed and sparsely placed" as stage 2 asks.
- ``fishbone``: two diagonal cross aisles rise in a V from the P&D point to the top corners;
  below them the picking aisles are horizontal, above them vertical; one-cell aisles that end at
  the walls: dense, with narrow and bent passages, as stage 3 asks.

Unseen layouts, after Ö. Öztürkoğlu, K. R. Gue and R. D. Meller, "Optimal unit-load warehouse
designs for single-command operations", IIE Transactions 44(6), 2012 (Chevron, Leaf) and the
non-traditional designs that line of work compares (Flying-V, diagonal and discrete cross aisles):

- ``chevron``: "a single, vertical cross aisle and picking aisles at angles 45 and 135 degrees":
  a two-cell central aisle from the P&D point to the back, and 45-degree picking aisles rising
  away from it on both sides. A front aisle serves the two lower corners, which no aisle from
  the centre reaches.
- ``discrete_cross_aisle``: a traditional layout (vertical picking aisles, front and back cross
  aisles) whose cross aisle is not a continuous line but one short gap cut through each inner
  rack, the gaps higher the farther the rack is from the P&D point, so that together they trace
  a V from the P&D point towards the top corners.
- ``diagonal_cross_aisle``: the same traditional layout with one straight diagonal cross aisle
  cut through all racks, from the bottom-left corner to the top-right corner.
- ``flying_v``: vertical picking aisles up to the back wall, a front aisle, and a V-shaped cross
  aisle rising from the P&D point to both side walls, which it meets a third of the way down
  from the back. (Gue & Meller's optimal V is slightly bent; at 16x16 a straight V is what fits.)
- ``leaf``: like fishbone, two cross aisles in a V from the P&D point, but "steeper than in a
  Fishbone design" (they reach the back a fifth of the width in from the sides); vertical
  picking aisles between them; outside them the source says only that the picking aisles are
  "at an angle that reduces expected travel": we use 45 degrees, rising outward, and a front
  aisle for the lower corners.

Every layout's free space must be one 4-connected region: a rasterization could cut off a pocket
(an aisle end no other aisle reaches), and :func:`_keep_largest_region` fills such pockets with
rack, deterministically (at the sizes we tried, 8 to 64, none needs it). Obstacle density grows
blank < rectangular < fishbone for n >= 11. ``maps/`` holds the 16x16 maps (``DEFAULT_SIZE``)
written by :func:`write_all`; ``paper_figures/layouts.png`` shows them (:func:`plot_layouts`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from clars.config import REPO_ROOT, schema_range
from clars.envs import mapfile, oracle

DEFAULT_SIZE = 16
N_TASKS = 300  # tasks per layout in maps/<layout>.tasks.csv
TASK_SEED = 2026  # task set of layout i is drawn from np.random.default_rng([TASK_SEED, i])
FIGURE_PATH = REPO_ROOT / "paper_figures" / "layouts.png"


# ---------------------------------------------------------------------------------------------
# Geometry helpers. A layout starts as all rack (True) or all floor (False), then aisles are
# carved (set False) or racks placed (set True).


def _walk(r0: int, c0: int, r1: int, c1: int) -> list[tuple[int, int]]:
    """Cells of a 4-connected staircase from (r0, c0) to (r1, c1) that hugs the straight line.

    Each step moves one cell along whichever axis keeps the cell centre closest to the line, so
    consecutive cells always share a side (a diagonal aisle the agent can actually walk along).
    """
    cells = [(r0, c0)]
    r, c = r0, c0
    dr, dc = r1 - r0, c1 - c0
    sr, sc = (dr > 0) - (dr < 0), (dc > 0) - (dc < 0)

    def off(rr, cc):  # proportional to the distance from (rr, cc) to the line: |cross product|
        return abs((rr - r0) * dc - (cc - c0) * dr)

    while (r, c) != (r1, c1):
        if c == c1 or (r != r1 and off(r + sr, c) <= off(r, c + sc)):
            r += sr
        else:
            c += sc
        cells.append((r, c))
    return cells


def _carve(grid: np.ndarray, cells) -> None:
    for r, c in cells:
        grid[r, c] = False


def _mirror_left(grid: np.ndarray) -> None:
    """Copy the left half onto the right half, in place (symmetric about the vertical centre)."""
    n = grid.shape[1]
    grid[:, n - (n // 2) :] = grid[:, : n // 2][:, ::-1]


def _from_centre(n: int) -> np.ndarray:
    """For each column, its index counted outward from the centre (0 = centre column(s))."""
    half = (n + 1) // 2
    k = np.arange(n)
    return np.where(k < half, half - 1 - k, k - (n - half))


def _span(cells, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the leftmost and rightmost column of a staircase (n / -1 in rows it misses)."""
    lo, hi = np.full(n, n), np.full(n, -1)
    for r, c in cells:
        lo[r], hi[r] = min(lo[r], c), max(hi[r], c)
    return lo, hi


def _rack_columns(n: int, rack: int, aisle: int) -> np.ndarray:
    """True for the columns of parallel vertical racks ``rack`` cells thick, ``aisle`` apart.

    The pattern is symmetric about the centre, with a rack on the centre line (half of it on each
    side for even n), so the front aisle meets a rack face at the P&D point, as in the drawings.
    """
    k = _from_centre(n)
    period = rack + aisle
    half_rack = rack // 2 if n % 2 == 0 else (rack + 1) // 2
    return ((k % period) < half_rack) | ((k % period) >= half_rack + aisle)


def _rising_racks(rows: np.ndarray, k: np.ndarray) -> np.ndarray:
    """True on racks of 45-degree picking aisles that rise away from the centre line.

    One cell outward and one cell up keeps ``rows + k`` constant, so each band of equal values is
    such a line. Two adjacent bands are the narrowest aisle a 4-connected agent can walk along
    (width sqrt 2); three make a rack about as thick (3/sqrt 2 cells) as the 2-cell vertical racks.
    """
    return (rows + k) % 5 >= 2


def _keep_largest_region(blocked: np.ndarray) -> np.ndarray:
    """Fill every free region but the largest (ties: the first in row-major order) with rack."""
    labels = oracle.components(blocked)
    sizes = np.bincount(labels[labels >= 0])
    return blocked | (labels != int(np.argmax(sizes)))


def _traditional(n: int) -> np.ndarray:
    """Dense traditional racks (2 thick, 1-cell picking aisles) with front and back cross aisles."""
    grid = np.zeros((n, n), dtype=bool)
    grid[1 : n - 1, _rack_columns(n, rack=2, aisle=1)] = True
    return grid


def _pd(n: int) -> tuple[int, int]:
    """The P&D cell: bottom row, left of centre (the layouts are mirror symmetric about it)."""
    return n - 1, (n - 1) // 2


# ---------------------------------------------------------------------------------------------
# The layouts.


def blank(n: int = DEFAULT_SIZE) -> np.ndarray:
    """No obstacles."""
    return np.zeros((n, n), dtype=bool)


def rectangular(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Traditional warehouse: parallel racks, wide aisles, cross aisles at front and back."""
    grid = np.zeros((n, n), dtype=bool)
    edge = 2 if n >= 12 else 1  # width of the front and back cross aisles
    grid[edge : n - edge, _rack_columns(n, rack=2, aisle=2)] = True
    return grid


def fishbone(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Gue & Meller fishbone: V of diagonal cross aisles, horizontal aisles below, vertical above."""
    grid = np.ones((n, n), dtype=bool)
    pr, pc = _pd(n)
    left = _walk(pr, pc, 0, 0)
    lo, hi = _span(left, n)
    rows = np.arange(n)[:, None]
    cols = np.arange(n)[None, :]
    below = cols < lo[:, None]  # left of (below) the left diagonal
    above = (cols > hi[:, None]) & (cols <= (n - 1) // 2)  # between the diagonals, left half
    horizontal = ((n - 1 - rows) % 3 == 0) & below  # picking aisles every third row from the front
    vertical = (_from_centre(n)[None, :] % 3 == 1) & above
    grid[horizontal | vertical] = False
    _carve(grid, left)
    _mirror_left(grid)
    return _keep_largest_region(grid)


def chevron(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Chevron: one vertical central cross aisle, picking aisles at 45 and 135 degrees."""
    k = _from_centre(n)
    rows = np.arange(n)[:, None]
    grid = _rising_racks(rows, k[None, :])
    grid[:, k == 0] = False  # central cross aisle
    grid[n - 1, :] = False  # front aisle
    return _keep_largest_region(grid)


def discrete_cross_aisle(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Traditional layout whose cross aisle is a V of short gaps cut through the racks."""
    grid = _traditional(n)
    racks = _rack_columns(n, rack=2, aisle=1)
    # Racks are runs of True columns. Cut one gap into each rack that has aisles on both sides;
    # the gaps step up evenly from 5 rows above the front (centre rack) to 4 rows below the back
    # (outermost inner racks), like a V cross aisle broken into pieces.
    edges = np.flatnonzero(np.diff(np.concatenate([[0], racks.astype(int), [0]])))
    inner = [(a, b) for a, b in zip(edges[::2], edges[1::2], strict=True) if a > 0 and b < n]
    k = _from_centre(n)
    steps = sorted({int(k[a:b].min()) for a, b in inner})  # distinct distances from the centre
    low, high = n - 5, 4
    for a, b in inner:
        j = steps.index(int(k[a:b].min()))
        row = low + (high - low) * j / max(len(steps) - 1, 1)
        grid[int(round(row)), a:b] = False
    return _keep_largest_region(grid)


def diagonal_cross_aisle(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Traditional layout with one straight diagonal cross aisle from corner to corner."""
    grid = _traditional(n)
    _carve(grid, _walk(n - 1, 0, 0, n - 1))
    return _keep_largest_region(grid)


def flying_v(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Gue & Meller Flying-V: vertical picking aisles and a V cross aisle from the P&D point."""
    grid = np.zeros((n, n), dtype=bool)
    grid[: n - 1, _rack_columns(n, rack=2, aisle=1)] = True  # racks up to the back wall
    pr, pc = _pd(n)
    _carve(grid, _walk(pr, pc, round((n - 1) / 3), 0))
    _mirror_left(grid)
    return _keep_largest_region(grid)


def leaf(n: int = DEFAULT_SIZE) -> np.ndarray:
    """Leaf: steep V of cross aisles, vertical aisles between them, 45-degree aisles outside."""
    grid = np.ones((n, n), dtype=bool)
    pr, pc = _pd(n)
    left = _walk(pr, pc, 0, round(n / 5))
    lo, hi = _span(left, n)
    rows = np.arange(n)[:, None]
    cols = np.arange(n)[None, :]
    k = _from_centre(n)[None, :]
    outside = cols < lo[:, None]
    inside = (cols > hi[:, None]) & (cols <= (n - 1) // 2)
    rising = ~_rising_racks(rows, k) & outside  # aisles rising away from the centre, as in chevron
    vertical = (k % 3 == 1) & inside
    grid[rising | vertical] = False
    _carve(grid, left)
    grid[n - 1, :] = False  # front aisle
    _mirror_left(grid)
    return _keep_largest_region(grid)


LAYOUTS: dict[str, Callable[[int], np.ndarray]] = {
    "blank": blank,
    "rectangular": rectangular,
    "fishbone": fishbone,
    "chevron": chevron,
    "discrete_cross_aisle": discrete_cross_aisle,
    "diagonal_cross_aisle": diagonal_cross_aisle,
    "flying_v": flying_v,
    "leaf": leaf,
}
TRAINING = ("blank", "rectangular", "fishbone")
UNSEEN = ("chevron", "discrete_cross_aisle", "diagonal_cross_aisle", "flying_v", "leaf")
TITLES = {
    "blank": "Blank",
    "rectangular": "Rectangular",
    "fishbone": "Fishbone",
    "chevron": "Chevron",
    "discrete_cross_aisle": "Discrete cross aisle",
    "diagonal_cross_aisle": "Diagonal cross aisle",
    "flying_v": "Flying-V",
    "leaf": "Leaf",
}


# ---------------------------------------------------------------------------------------------
# Task sets, files, figure, command line.


def make_tasks(blocked: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` random solvable tasks on ``blocked``: int64 (n, 5) rows of start, goal, optimal length.

    Start and goal are drawn uniformly from the free cells (the paper: "the agent starts and ends
    at random traversable positions"), distinct, and redrawn if no path joins them.
    """
    blocked = np.asarray(blocked, dtype=bool)
    free = np.argwhere(~blocked)
    if len(free) < 2:
        raise ValueError("a task needs at least two free cells")
    fields: dict[tuple[int, int], np.ndarray] = {}  # one BFS per distinct goal
    tasks = []
    attempts = 0
    while len(tasks) < n:
        attempts += 1
        if attempts > 100 * n + 1000:
            raise ValueError("too few solvable start/goal pairs on this map")
        i, j = rng.choice(len(free), size=2, replace=False)
        (sr, sc), (gr, gc) = free[i].tolist(), free[j].tolist()
        if (gr, gc) not in fields:
            fields[gr, gc] = oracle.distance_field(blocked, (gr, gc))
        length = int(fields[gr, gc][sr, sc])
        if length > 0:
            tasks.append((sr, sc, gr, gc, length))
    return np.array(tasks, dtype=np.int64).reshape(n, 5)


def write_all(
    maps_dir=mapfile.MAPS_DIR, size: int = DEFAULT_SIZE, n_tasks: int = N_TASKS, seed: int = TASK_SEED
) -> dict[str, np.ndarray]:
    """Write ``<layout>.map`` and ``<layout>.tasks.csv`` for every layout; return the maps.

    The same arguments give the same bytes on every run: the maps are pure functions of ``size``
    and the task set of the i-th layout comes from ``np.random.default_rng([seed, i])``.
    """
    maps_dir = Path(maps_dir)
    maps = {}
    for i, (name, make) in enumerate(LAYOUTS.items()):
        blocked = make(size)
        assert oracle.is_connected(blocked), name  # guaranteed by _keep_largest_region
        tasks = make_tasks(blocked, n_tasks, np.random.default_rng([seed, i]))
        mapfile.write_map(maps_dir / f"{name}.map", blocked)
        mapfile.write_tasks(maps_dir / f"{name}.tasks.csv", tasks)
        maps[name] = blocked
    return maps


def plot_layouts(path=FIGURE_PATH, maps: dict[str, np.ndarray] | None = None, size: int = DEFAULT_SIZE) -> None:
    """Draw the eight layouts in a 2x4 grid of titled panels (racks dark) and save as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap

    from clars.io import atomic_path

    maps = maps if maps is not None else {name: make(size) for name, make in LAYOUTS.items()}
    fig, axes = plt.subplots(2, 4, figsize=(13, 7.4), layout="constrained")
    cmap = ListedColormap(["#ffffff", "#3b4252"])
    for ax, (name, blocked) in zip(axes.flat, maps.items(), strict=True):
        h, w = blocked.shape
        ax.imshow(blocked, cmap=cmap, vmin=0, vmax=1, interpolation="nearest")
        # Thin cell borders make single-cell aisles and staircases readable.
        ax.set_xticks(np.arange(-0.5, w, 1), minor=True)
        ax.set_yticks(np.arange(-0.5, h, 1), minor=True)
        ax.grid(which="minor", color="#d8dee9", linewidth=0.4)
        ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
        ax.plot([(w - 1) / 2], [h - 1], marker="^", color="#bf616a", markersize=7)
        stage = "training" if name in TRAINING else "unseen"
        ax.set_title(f"{TITLES[name]} ({stage})\n{h}x{w}, {int(blocked.sum())} rack cells", fontsize=10)
    fig.suptitle("Warehouse layouts (dark: racks, white: aisles, triangle: P&D point)")
    with atomic_path(path) as tmp:
        # No "Software" stamp: the PNG bytes then depend only on the maps and matplotlib.
        fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})
    plt.close(fig)


def cli_maps(args) -> int:
    """``clars maps``: regenerate maps/ (``args.out``, ``args.size``) and the layouts figure.

    The figure goes to paper_figures/layouts.png when writing the default maps/ folder, else to
    <out>/layouts.png (a trial run never touches the paper's figure).
    """
    out = Path(getattr(args, "out", None) or mapfile.MAPS_DIR)
    size = DEFAULT_SIZE if getattr(args, "size", None) is None else int(args.size)
    largest = int(schema_range("grid_size")[1])  # no run trains on a larger grid
    if not 8 <= size <= largest:
        raise mapfile.MapError(f"--size {size}: the layouts need a grid of at least 8x8 and at most "
                               f"{largest}x{largest} (grid_size's limit)")
    figure = FIGURE_PATH if out.resolve() == mapfile.MAPS_DIR.resolve() else out / "layouts.png"
    maps = write_all(out, size=size)
    plot_layouts(figure, maps)
    for name, blocked in maps.items():
        print(f"{out / (name + '.map')}: {blocked.shape[0]}x{blocked.shape[1]}, {int((~blocked).sum())} free cells")
    print(f"{figure}: written")
    return 0


def cli_check_map(args) -> int:
    """``clars check-map PATH``: print "PATH: ok HxW, F free cells" or raise MapError; with
    ``--write-tasks N``, also draw the map's fixed task set beside it, as `write_all` draws the layouts'."""
    blocked = mapfile.read_map(args.path)
    h, w = blocked.shape
    tasks = mapfile.tasks_path(args.path)
    most = int(schema_range("grid_size")[1])
    if args.write_tasks and max(h, w) > most:
        raise mapfile.MapError(f"{args.path}: a {h}x{w} map is larger than any run can train on "
                               f"(grid_size at most {most}), so it takes no task set")
    if args.write_tasks and tasks.exists():
        raise mapfile.MapError(f"{tasks}: exists already (a task set is kept once drawn); remove it to draw another")
    print(f"{args.path}: ok {h}x{w}, {int((~blocked).sum())} free cells")
    if args.write_tasks:
        mapfile.write_tasks(tasks, make_tasks(blocked, args.write_tasks, np.random.default_rng(args.seed)))
        print(f"{tasks}: {args.write_tasks} tasks (seed {args.seed})")
    return 0
