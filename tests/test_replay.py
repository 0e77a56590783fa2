"""Tests of clars.training.replay: ring buffer bookkeeping, the sum tree, PER sampling and weights, checkpoints."""

import io

import numpy as np
import pytest

from clars.training.replay import CORE_FIELDS, PrioritizedReplayBuffer, ReplayBuffer, SumTree

EXTRA = ("r_in", "r_ex")


def make_batch(n, start=0, extra=EXTRA):
    """N distinct transitions; transition k (counting from `start`) is recognisable by reward == k."""
    k = np.arange(start, start + n)
    batch = {
        "map_id": k % 3,
        "agent": np.stack([k % 20, (k // 20) % 20], axis=1),
        "goal": np.stack([(k + 1) % 20, (k + 2) % 20], axis=1),
        "action": k % 4,
        "reward": k.astype(np.float64),
        "next_agent": np.stack([(k + 3) % 20, k % 20], axis=1),
        "done": k % 5 == 0,
    }
    batch |= {name: k * (j + 2.0) for j, name in enumerate(extra)}
    return batch


def filled_per(capacity=50, n=40, seed=0, alpha=0.6, eps=1e-3):
    buf = PrioritizedReplayBuffer(capacity, np.random.default_rng(seed), alpha=alpha, eps=eps, extra_fields=EXTRA)
    buf.add(make_batch(n))
    return buf


# --- ReplayBuffer -------------------------------------------------------------------------------


def test_storage_dtypes_and_shapes():
    buf = ReplayBuffer(10, np.random.default_rng(0), extra_fields=EXTRA)
    buf.add(make_batch(4))
    _, batch = buf.sample(6)
    for name, (dtype, shape) in CORE_FIELDS.items():
        assert batch[name].dtype == dtype and batch[name].shape == (6, *shape), name
    for name in EXTRA:
        assert batch[name].dtype == np.float32 and batch[name].shape == (6,)


def test_gathered_fields_belong_to_the_same_transition():
    buf = ReplayBuffer(100, np.random.default_rng(1), extra_fields=EXTRA)
    buf.add(make_batch(100))
    idx, batch = buf.sample(64)
    k = batch["reward"].astype(np.int64)
    np.testing.assert_array_equal(k, idx)  # slot i holds transition i
    for name, values in make_batch(100).items():
        np.testing.assert_array_equal(batch[name], np.asarray(values)[k].astype(batch[name].dtype), err_msg=name)


def test_ring_wraps_around_the_end():
    buf = ReplayBuffer(5, np.random.default_rng(0), extra_fields=EXTRA)
    np.testing.assert_array_equal(buf.add(make_batch(3, start=0)), [0, 1, 2])
    np.testing.assert_array_equal(buf.add(make_batch(4, start=3)), [3, 4, 0, 1])
    assert len(buf) == 5
    np.testing.assert_array_equal(buf.gather(np.arange(5))["reward"], [5, 6, 2, 3, 4])
    np.testing.assert_array_equal(buf.add(make_batch(1, start=7)), [2])  # the oldest slot is next


@pytest.mark.parametrize("first", [0, 2, 4])
def test_over_capacity_add_equals_one_by_one_adds(first):
    rng = np.random.default_rng(0)
    bulk, single = ReplayBuffer(5, rng, EXTRA), ReplayBuffer(5, rng, EXTRA)
    for buf in (bulk, single):
        buf.add(make_batch(first, start=100))
    written = bulk.add(make_batch(12))
    for k in range(12):
        single.add(make_batch(1, start=k))
    np.testing.assert_array_equal(bulk.gather(written)["reward"], np.arange(7, 12))  # the last 5 are kept
    assert len(bulk) == len(single) == 5
    a, b = bulk.state_dict(), single.state_dict()
    assert a.keys() == b.keys()
    for key in a:
        if key != "rng_state":
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_uniform_sampling_covers_only_filled_slots():
    for buf in (ReplayBuffer(100, np.random.default_rng(3), EXTRA), filled_per(capacity=100, n=0)):
        buf.add(make_batch(7))
        sample = buf.sample if isinstance(buf, ReplayBuffer) else buf.sample_uniform
        idx, batch = sample(5000)
        assert set(idx.tolist()) == set(range(7))
        np.testing.assert_array_equal(batch["reward"], idx)


def test_add_rejects_wrong_fields_and_shapes():
    buf = ReplayBuffer(10, np.random.default_rng(0), extra_fields=EXTRA)
    batch = make_batch(3)
    with pytest.raises(ValueError, match="missing keys"):
        buf.add({k: v for k, v in batch.items() if k != "r_in"})
    with pytest.raises(ValueError, match="unexpected keys"):
        buf.add(batch | {"typo": np.zeros(3)})
    with pytest.raises(ValueError, match="'agent' has shape"):
        buf.add(batch | {"agent": np.zeros((3, 3))})
    with pytest.raises(ValueError, match="empty"):
        buf.sample(4)
    assert len(buf) == 0


# --- SumTree ------------------------------------------------------------------------------------


@pytest.mark.parametrize("capacity", [1, 2, 7, 64, 1000])
def test_sum_tree_totals_match_leaves_after_random_updates(capacity):
    rng = np.random.default_rng(capacity)
    tree = SumTree(capacity)
    leaves = np.zeros(capacity)
    for _ in range(50):
        idx = rng.integers(0, capacity, size=rng.integers(1, 40))  # with repeats
        vals = rng.exponential(size=idx.size)
        tree.update(idx, vals)
        for i, v in zip(idx, vals, strict=True):  # reference: apply in order
            leaves[i] = v
        np.testing.assert_array_equal(tree[np.arange(capacity)], leaves)
        assert tree.total == pytest.approx(leaves.sum(), rel=1e-12)
    # Every internal node is exactly the sum of its children (no drift from delta updates).
    t = tree._tree
    parents = np.arange(1, tree._offset)
    np.testing.assert_array_equal(t[parents], t[2 * parents] + t[2 * parents + 1])


def test_sum_tree_repeated_indices_last_wins_and_max_is_running():
    tree = SumTree(8)
    tree.update([3, 3, 5, 3], [1.0, 9.0, 2.0, 4.0])
    np.testing.assert_array_equal(tree[[3, 5]], [4.0, 2.0])
    assert tree.total == 6.0
    assert tree.max == 4.0  # 9.0 was overwritten in the same call, so it was never stored
    tree.update([3], [0.5])
    assert tree.max == 4.0  # running maximum: does not decrease


def test_sum_tree_find_matches_searchsorted():
    rng = np.random.default_rng(5)
    vals = rng.integers(0, 5, size=37).astype(float)  # integers: every partial sum is exact
    tree = SumTree(37)
    tree.update(np.arange(37), vals)
    s = rng.uniform(0, tree.total, size=2000)
    s[:37] = np.cumsum(vals) - vals  # left edge of every leaf's interval
    expected = np.searchsorted(np.cumsum(vals), s, side="right")
    np.testing.assert_array_equal(tree.find(s), expected)
    assert np.all(vals[tree.find(s)] > 0)


def test_sum_tree_find_never_returns_an_empty_leaf():
    tree = SumTree(10)  # padding leaves 10..15 and unfilled leaves 3..9 are 0
    tree.update([0, 1, 2], [0.1, 0.2, 0.3])
    total = tree.total
    s = np.array([total, np.nextafter(total, np.inf), total * (1 + 1e-9), 1e300])
    np.testing.assert_array_equal(tree.find(s), [2, 2, 2, 2])
    tree.update([2], [0.0])  # a zero leaf in the middle is skipped too
    np.testing.assert_array_equal(tree.find([0.35, tree.total]), [1, 1])


def test_sum_tree_state_dict_round_trip_is_exact():
    rng = np.random.default_rng(7)
    tree = SumTree(100)
    tree.update(rng.integers(0, 100, 300), rng.random(300))
    copy = SumTree(100)
    copy.load_state_dict(tree.state_dict())
    np.testing.assert_array_equal(copy._tree, tree._tree)
    assert copy.max == tree.max


# --- PrioritizedReplayBuffer --------------------------------------------------------------------


def test_new_transitions_get_max_priority():
    buf = filled_per(n=4)
    np.testing.assert_array_equal(buf.tree[np.arange(4)], 1.0)  # 1.0 before any update
    buf.update_priorities([0, 1], [10.0, 0.0])
    p_max = (10.0 + buf.eps) ** buf.alpha
    idx = buf.add(make_batch(2, start=4))
    np.testing.assert_allclose(buf.tree[idx], p_max)
    buf.update_priorities(np.arange(6), np.zeros(6))  # lowering every priority keeps the running max
    np.testing.assert_allclose(buf.tree[buf.add(make_batch(1, start=6))], p_max)


def test_sampling_frequencies_match_priorities():
    buf = filled_per(capacity=16, n=10, seed=11, alpha=0.7, eps=0.01)
    td = np.array([0.0, 0.1, 0.2, 0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0])
    buf.update_priorities(np.arange(10), td)
    p = (np.abs(td) + 0.01) ** 0.7
    expected = p / p.sum()
    counts = np.zeros(10)
    n_batches, batch_size = 400, 64
    for _ in range(n_batches):
        idx, _, _ = buf.sample(batch_size, beta=0.4)
        counts += np.bincount(idx, minlength=16)[:10]
        assert idx.max() < 10
    n = n_batches * batch_size
    chi2 = ((counts - n * expected) ** 2 / (n * expected)).sum()
    # 9 degrees of freedom: the 99.9% quantile is 27.9. Stratification only lowers the spread.
    assert chi2 < 30.0, (chi2, counts / n, expected)


@pytest.mark.parametrize("beta", [0.0, 0.4, 1.0])
def test_importance_weights_follow_the_definition(beta):
    alpha, eps = 0.6, 1e-3
    buf = filled_per(capacity=50, n=40, seed=2, alpha=alpha, eps=eps)
    td = np.random.default_rng(9).normal(size=40) * 3
    buf.update_priorities(np.arange(40), td)
    idx, batch, w = buf.sample(32, beta)
    # Independent computation from the definition: P(i) = p_i / sum p, w = (N P(i))^-beta / max w.
    p = (np.abs(td) + eps) ** alpha
    ref = (40 * (p[idx] / p.sum())) ** -beta
    ref /= ref.max()
    assert w.dtype == np.float32 and w.shape == (32,)
    np.testing.assert_allclose(w, ref, rtol=1e-6)
    assert w.max() == 1.0
    np.testing.assert_array_equal(batch["reward"], idx)


def test_update_priorities_with_repeated_indices():
    buf = filled_per(n=10, alpha=0.5, eps=0.0 + 1e-6)
    buf.update_priorities([3, 3, 5, 3], [1.0, -9.0, 2.0, -4.0])
    np.testing.assert_allclose(buf.tree[[3, 5]], np.sqrt([4.0 + 1e-6, 2.0 + 1e-6]))
    assert buf.tree.total == pytest.approx(8 + np.sqrt(4 + 1e-6) + np.sqrt(2 + 1e-6), rel=1e-12)


def test_update_priorities_rejects_bad_input():
    buf = filled_per(n=10)
    with pytest.raises(ValueError, match="finite"):
        buf.update_priorities([1], [np.nan])
    with pytest.raises(ValueError, match="filled slots"):
        buf.update_priorities([10], [1.0])
    assert buf.tree.total == 10.0  # nothing changed


def test_per_sampling_from_a_partly_filled_buffer_stays_in_filled_slots():
    buf = filled_per(capacity=1000, n=3)
    buf.update_priorities([0, 1, 2], [0.0, 0.0, 50.0])  # the last filled slot holds most of the mass
    for _ in range(200):
        idx, _, w = buf.sample(64, beta=0.5)
        assert idx.max() < 3 and np.all(np.isfinite(w))


def _assert_same_future(a, b):
    for _ in range(5):
        ia, ba, wa = a.sample(16, beta=0.5)
        ib, bb, wb = b.sample(16, beta=0.5)
        np.testing.assert_array_equal(ia, ib)
        np.testing.assert_array_equal(wa, wb)
        for name in ba:
            np.testing.assert_array_equal(ba[name], bb[name])
        np.testing.assert_array_equal(a.sample_uniform(8)[0], b.sample_uniform(8)[0])
        a.update_priorities(ia, wa * 3)
        b.update_priorities(ib, wb * 3)
        np.testing.assert_array_equal(a.add(make_batch(7, start=1000)), b.add(make_batch(7, start=1000)))


def _used_buffer():
    buf = filled_per(capacity=30, n=45, seed=4)  # wrapped: pos != 0
    idx, _, _ = buf.sample(16, beta=0.5)
    buf.update_priorities(idx, np.random.default_rng(8).normal(size=16))
    return buf


def test_state_dict_round_trip_gives_identical_future_samples():
    buf = _used_buffer()
    d = buf.state_dict()
    for key, value in d.items():  # flat, and only types a weights_only checkpoint can hold
        assert isinstance(value, int | float | str) or (isinstance(value, np.ndarray) and value.dtype != object), key
    restored = PrioritizedReplayBuffer(30, np.random.default_rng(999), alpha=0.6, eps=1e-3, extra_fields=EXTRA)
    restored.load_state_dict(d)
    _assert_same_future(buf, restored)


def test_state_dict_survives_torch_weights_only_checkpoint():
    torch = pytest.importorskip("torch")
    buf = _used_buffer()
    tensors = {k: torch.from_numpy(v) if isinstance(v, np.ndarray) else v for k, v in buf.state_dict().items()}
    f = io.BytesIO()
    torch.save(tensors, f)
    f.seek(0)
    loaded = torch.load(f, weights_only=True)
    restored = PrioritizedReplayBuffer(30, np.random.default_rng(999), alpha=0.6, eps=1e-3, extra_fields=EXTRA)
    restored.load_state_dict({k: v.numpy() if isinstance(v, torch.Tensor) else v for k, v in loaded.items()})
    _assert_same_future(buf, restored)


def test_uniform_buffer_state_dict_round_trip():
    buf = ReplayBuffer(20, np.random.default_rng(6), EXTRA)
    buf.add(make_batch(13))
    restored = ReplayBuffer(20, np.random.default_rng(0), EXTRA)
    restored.load_state_dict(buf.state_dict())
    assert len(restored) == 13
    np.testing.assert_array_equal(buf.sample(50)[0], restored.sample(50)[0])
    np.testing.assert_array_equal(buf.add(make_batch(10)), restored.add(make_batch(10)))


def test_load_state_dict_rejects_a_mismatched_configuration():
    d = _used_buffer().state_dict()
    other_alpha = PrioritizedReplayBuffer(30, np.random.default_rng(0), alpha=0.5, eps=1e-3, extra_fields=EXTRA)
    with pytest.raises(ValueError, match="alpha"):
        other_alpha.load_state_dict(d)
    other_capacity = PrioritizedReplayBuffer(31, np.random.default_rng(0), alpha=0.6, eps=1e-3, extra_fields=EXTRA)
    with pytest.raises(ValueError, match="capacity"):
        other_capacity.load_state_dict(d)
    other_fields = PrioritizedReplayBuffer(30, np.random.default_rng(0), alpha=0.6, eps=1e-3)
    with pytest.raises(ValueError, match="unexpected keys"):
        other_fields.load_state_dict(d)
    assert len(other_fields) == 0  # left untouched


def test_sample_recent_draws_only_the_latest_slots_across_the_wrap():
    buffer = ReplayBuffer(8, np.random.default_rng(0))
    for start in (0, 6):  # 12 transitions into 8 slots: the ring has wrapped
        n = 6
        buffer.add({"map_id": np.zeros(n), "agent": np.zeros((n, 2)), "goal": np.zeros((n, 2)),
                    "action": np.zeros(n), "reward": np.arange(start, start + n), "next_agent": np.zeros((n, 2)),
                    "done": np.zeros(n, bool)})
    _, batch = buffer.sample_recent(200, window=3)
    assert set(batch["reward"].tolist()) == {9.0, 10.0, 11.0}
