"""Warehouse layouts: shape, connectivity, curriculum density order, pinned files and task sets."""

import argparse

import numpy as np
import pytest

from clars.envs import layouts, mapfile, oracle

SIZES = (11, 12, 16, 20, 21, 32)


def test_registry():
    assert tuple(layouts.LAYOUTS) == layouts.TRAINING + layouts.UNSEEN
    assert layouts.TRAINING == ("blank", "rectangular", "fishbone")
    assert set(layouts.TITLES) == set(layouts.LAYOUTS)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("name", list(layouts.LAYOUTS))
def test_layout_is_one_connected_region(name, n):
    blocked = layouts.LAYOUTS[name](n)
    assert blocked.shape == (n, n) and blocked.dtype == bool
    assert oracle.is_connected(blocked)
    assert not blocked[layouts._pd(n)], "the P&D point is an aisle"
    if name != "diagonal_cross_aisle":  # the only design that is not mirror symmetric
        np.testing.assert_array_equal(blocked, blocked[:, ::-1])


@pytest.mark.parametrize("n", SIZES)
def test_curriculum_density_increases(n):
    density = [layouts.LAYOUTS[name](n).mean() for name in layouts.TRAINING]
    assert density[0] == 0.0
    assert density[0] < density[1] < density[2]


def test_unseen_layouts_are_warehouses():
    """Each unseen 20x20 layout has racks (dense like fishbone, not like blank) and differs from all others."""
    maps = {name: make(20) for name, make in layouts.LAYOUTS.items()}
    for name in layouts.UNSEEN:
        assert 0.35 < maps[name].mean() < 0.7, name
    texts = {mapfile.format_map(b) for b in maps.values()}
    assert len(texts) == len(maps)


def test_walk_is_four_connected():
    for r0, c0, r1, c1 in [(19, 9, 0, 0), (0, 0, 3, 17), (5, 5, 5, 0), (2, 7, 2, 7), (0, 9, 19, 4)]:
        cells = layouts._walk(r0, c0, r1, c1)
        assert cells[0] == (r0, c0) and cells[-1] == (r1, c1)
        steps = np.abs(np.diff(np.array(cells), axis=0)).sum(axis=1)
        assert (steps == 1).all()
        assert len(cells) == abs(r1 - r0) + abs(c1 - c0) + 1  # monotone: no detours


def test_keep_largest_region_fills_pockets():
    blocked = np.array([[0, 1, 0, 0], [1, 1, 0, 0], [0, 1, 1, 1]], dtype=bool)
    fixed = layouts._keep_largest_region(blocked)
    expected = np.array([[1, 1, 0, 0], [1, 1, 0, 0], [1, 1, 1, 1]], dtype=bool)
    np.testing.assert_array_equal(fixed, expected)


def test_make_tasks_valid_and_seeded():
    blocked = layouts.fishbone(20)
    tasks = layouts.make_tasks(blocked, 50, np.random.default_rng(7))
    again = layouts.make_tasks(blocked, 50, np.random.default_rng(7))
    np.testing.assert_array_equal(tasks, again)
    assert tasks.shape == (50, 5) and tasks.dtype == np.int64
    for sr, sc, gr, gc, length in tasks:
        assert not blocked[sr, sc] and not blocked[gr, gc] and (sr, sc) != (gr, gc)
        assert length == oracle.shortest_path_length(blocked, (sr, sc), (gr, gc)) > 0


def test_make_tasks_skips_unsolvable_pairs():
    split = np.array([[0, 0, 1, 0, 0]], dtype=bool)  # two regions of two cells
    tasks = layouts.make_tasks(split, 20, np.random.default_rng(0))
    assert (tasks[:, 4] == 1).all()
    with pytest.raises(ValueError):
        layouts.make_tasks(np.array([[0, 1, 0]], dtype=bool), 1, np.random.default_rng(0))


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    """Run ``clars maps`` into a scratch folder (the figure goes there too, not to paper_figures/)."""
    out = tmp_path_factory.mktemp("maps")
    assert layouts.cli_maps(argparse.Namespace(out=str(out), size=None)) == 0
    return out


def test_committed_maps_are_exactly_what_the_generator_writes(regenerated):
    committed = sorted(p.name for p in mapfile.MAPS_DIR.iterdir())
    expected = sorted(f"{name}{ext}" for name in layouts.LAYOUTS for ext in (".map", ".tasks.csv"))
    assert committed == expected
    for name in expected:
        assert (mapfile.MAPS_DIR / name).read_bytes() == (regenerated / name).read_bytes(), name


def test_figure_written(regenerated):
    for png in (regenerated / "layouts.png", layouts.FIGURE_PATH):
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.mark.parametrize("name", list(layouts.LAYOUTS))
def test_committed_task_sets_are_valid(name):
    _, blocked = mapfile.load_map(name)
    tasks = mapfile.read_tasks(mapfile.MAPS_DIR / f"{name}.tasks.csv", blocked)  # checks BFS lengths
    assert tasks.shape == (layouts.N_TASKS, 5)
    assert not blocked[tasks[:, 0], tasks[:, 1]].any() and not blocked[tasks[:, 2], tasks[:, 3]].any()
    assert ((tasks[:, 0] != tasks[:, 2]) | (tasks[:, 1] != tasks[:, 3])).all()
    assert (tasks[:, 4] >= np.abs(tasks[:, 0] - tasks[:, 2]) + np.abs(tasks[:, 1] - tasks[:, 3])).all()


@pytest.mark.parametrize("size", [0, 4, 129])  # 0 once meant the default; larger than any run's grid_size
def test_cli_maps_rejects_grids_the_layouts_or_a_run_cannot_have(tmp_path, size):
    need = f"--size {size}: the layouts need a grid of at least 8x8 and at most 128x128"
    with pytest.raises(mapfile.MapError, match=need):
        layouts.cli_maps(argparse.Namespace(out=str(tmp_path), size=size))
    assert not any(tmp_path.iterdir())
