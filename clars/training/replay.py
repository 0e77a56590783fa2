"""Experience replay: a uniform ring buffer and proportional prioritized replay (PER).

Storage layout
--------------
A transition is stored as a handful of small integers, not as a grid:

============  =========  =======  ==============================================
field         dtype      shape    meaning
============  =========  =======  ==============================================
map_id        int8       ()       which map (index into the run's list of maps)
agent         int16      (2,)     agent (row, col) before the step
goal          int16      (2,)     goal (row, col)
action        int8       ()       action taken (clars.envs.gridpath.MOVES index)
reward        float32    ()       reward the learner trains on
next_agent    int16      (2,)     agent (row, col) after the step
done          bool       ()       episode ended by termination (not truncation)
<extra>       float32    ()       one per name in ``extra_fields`` (e.g. r_in, r_ex)
============  =========  =======  ==============================================

Each field is one preallocated numpy array of length ``capacity`` (structure of arrays), so a
batch is gathered with one fancy-index per field. Why positions instead of observations: the
obstacle layout is fixed per map and the goal is fixed per episode, so everything a grid
observation holds is determined by (map_id, agent, goal). The learner keeps one obstacle grid
per map and builds the network input for a whole batch in one vectorized op (index the map
stack with map_id, then scatter the agent and goal cells). A transition costs 19 bytes here
(+4 per extra field) instead of two 3x16x16 float32 grids (6.1 kB), a 100k buffer fits in a
few MB, and a batch is gathered in microseconds.

Randomness comes only from the ``np.random.Generator`` passed to the constructor. That
generator is part of the buffer's state: ``state_dict()`` records it and ``load_state_dict()``
restores it in place, so a restored buffer draws exactly the samples the original would have
drawn. Give each buffer its own generator (e.g. spawned from the run's seed sequence).

``state_dict()`` returns a flat ``dict[str, np.ndarray | int | str]``: the arrays use only
dtypes torch can hold (bool, int8, int16, int64, float32, float64) and the generator's state is
JSON text (`clars.training.setup.rng_state`, as the run's own generator is kept), so a checkpoint
made of ``torch.from_numpy`` tensors loads with ``torch.load(..., weights_only=True)``.

Errors from calling the API wrongly (bad shapes, missing fields, a state dict from another
configuration) raise ``ValueError``; the caller that knows the checkpoint file name can re-raise
them as a ``ClarsError`` naming that file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from clars.training.setup import rng_state, set_rng_state

#: The fields every transition has: name -> (dtype, per-transition shape).
CORE_FIELDS: dict[str, tuple[type, tuple[int, ...]]] = {
    "map_id": (np.int8, ()),
    "agent": (np.int16, (2,)),
    "goal": (np.int16, (2,)),
    "action": (np.int8, ()),
    "reward": (np.float32, ()),
    "next_agent": (np.int16, (2,)),
    "done": (np.bool_, ()),
}


def _check_rng(rng: np.random.Generator) -> None:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    # Checked up front so the problem shows at construction, not at the first checkpoint.
    rng_state(rng)


def _check_batch_size(batch_size: int, size: int) -> None:
    if size == 0:
        raise ValueError("sample: the buffer is empty")
    if int(batch_size) != batch_size or batch_size < 1:
        raise ValueError(f"sample: batch_size must be a positive integer, got {batch_size!r}")


def _check_keys(d: Mapping[str, object], expected: set[str], what: str) -> None:
    missing, unexpected = expected - d.keys(), d.keys() - expected
    if missing or unexpected:
        raise ValueError(f"{what}: missing keys {sorted(missing)}, unexpected keys {sorted(unexpected)}")


class ReplayBuffer:
    """Uniform ring buffer of transitions stored as compact positions (see the module docstring).

    Args:
        capacity: maximum number of transitions; the oldest are overwritten first.
        rng: the only source of randomness for sampling.
        extra_fields: names of additional float32 scalar fields (e.g. ``("r_in", "r_ex")``).
    """

    def __init__(self, capacity: int, rng: np.random.Generator, extra_fields: Sequence[str] = ()):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        _check_rng(rng)
        extra_fields = tuple(extra_fields)
        clash = [n for n in extra_fields if n in CORE_FIELDS]
        if clash or len(set(extra_fields)) != len(extra_fields):
            raise ValueError(f"extra_fields must be distinct and not core field names, got {extra_fields}")
        self.capacity = int(capacity)
        self.rng = rng
        self.extra_fields = extra_fields
        self.specs = dict(CORE_FIELDS) | {name: (np.float32, ()) for name in extra_fields}
        self._data = {name: np.zeros((self.capacity, *shape), dtype) for name, (dtype, shape) in self.specs.items()}
        self._pos = 0  # next slot to write
        self._size = 0  # filled slots are always 0 .. size-1 (the ring fills from 0 before wrapping)

    @property
    def fields(self) -> tuple[str, ...]:
        return tuple(self.specs)

    def __len__(self) -> int:
        return self._size

    def add(self, batch: Mapping[str, np.ndarray]) -> np.ndarray:
        """Append a batch of N transitions (one array per field, leading dimension N).

        The batch may wrap around the end of the ring. If N > capacity only the last
        ``capacity`` transitions are kept, leaving the buffer exactly as N one-by-one adds would.
        Returns the slot indices written (int64), in the order of the kept transitions.
        """
        _check_keys(batch, set(self.specs), "add")
        arrays = {name: np.asarray(batch[name]) for name in self.specs}
        n = arrays["action"].shape[0] if arrays["action"].ndim else 0  # a 0-d field fails the check below
        for name, (_, shape) in self.specs.items():
            if arrays[name].shape != (n, *shape):
                raise ValueError(f"add: field {name!r} has shape {arrays[name].shape}, expected {(n, *shape)}")
        skip = max(n - self.capacity, 0)  # rows that would be overwritten within this very batch
        idx = (self._pos + skip + np.arange(n - skip)) % self.capacity
        for name, values in arrays.items():
            self._data[name][idx] = values[skip:]  # assignment casts to the storage dtype
        self._pos = (self._pos + n) % self.capacity
        self._size = min(self._size + n, self.capacity)
        return idx

    def gather(self, indices: np.ndarray) -> dict[str, np.ndarray]:
        """The transitions at ``indices`` as a dict of fresh arrays (copies, safe to modify)."""
        return {name: arr[indices] for name, arr in self._data.items()}

    def sample(self, batch_size: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Draw ``batch_size`` filled slots uniformly, with replacement. Returns (indices, batch)."""
        _check_batch_size(batch_size, self._size)
        indices = self.rng.integers(0, self._size, size=batch_size)
        return indices, self.gather(indices)

    def sample_recent(self, batch_size: int, window: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Draw ``batch_size`` of the ``window`` most recently written slots uniformly, with
        replacement (the nearly on-policy data of the ARS updates). Returns (indices, batch)."""
        _check_batch_size(batch_size, self._size)
        back = self.rng.integers(1, min(window, self._size) + 1, size=batch_size)
        indices = (self._pos - back) % self.capacity
        return indices, self.gather(indices)

    def state_dict(self) -> dict[str, np.ndarray | int]:
        """Everything needed to resume: filled slots, ring position, and the generator state."""
        d: dict[str, np.ndarray | int] = {
            "capacity": self.capacity,
            "pos": self._pos,
            "size": self._size,
            "rng_state": rng_state(self.rng),
        }
        for name, arr in self._data.items():
            d[f"data.{name}"] = arr[: self._size].copy()  # copy: the caller may keep it past later adds
        return d

    def _state_keys(self) -> set[str]:
        return {"capacity", "pos", "size", "rng_state"} | {f"data.{name}" for name in self.specs}

    def load_state_dict(self, d: Mapping[str, object]) -> None:
        """Restore from :meth:`state_dict` output (arrays may be numpy arrays or CPU tensors)."""
        _check_keys(d, self._state_keys(), "load_state_dict")
        capacity, pos, size = int(d["capacity"]), int(d["pos"]), int(d["size"])
        if capacity != self.capacity:
            raise ValueError(f"load_state_dict: saved capacity {capacity}, this buffer has {self.capacity}")
        if not (0 <= size <= capacity and 0 <= pos < capacity and (size == capacity or pos == size)):
            raise ValueError(f"load_state_dict: inconsistent pos={pos}, size={size} for capacity {capacity}")
        arrays = {name: np.asarray(d[f"data.{name}"]) for name in self.specs}
        for name, (_, shape) in self.specs.items():
            if arrays[name].shape != (size, *shape):
                got, want = arrays[name].shape, (size, *shape)
                raise ValueError(f"load_state_dict: data.{name} has shape {got}, expected {want}")
        set_rng_state(self.rng, d["rng_state"])
        for name, arr in self._data.items():
            arr[:size] = arrays[name]
            arr[size:] = 0
        self._pos, self._size = pos, size


class SumTree:
    """Array-based binary sum tree over ``capacity`` non-negative leaf values.

    Node 1 is the root, node k has children 2k and 2k+1, and the leaves are nodes
    ``offset .. offset + capacity - 1`` where ``offset`` is capacity rounded up to a power of two,
    so every leaf has the same depth and one vectorized step per level serves a whole batch.
    Padding leaves stay 0. Internal nodes are always recomputed as the sum of their two children
    (never updated by adding a delta), so float rounding does not accumulate over updates.
    """

    def __init__(self, capacity: int):
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"capacity must be a positive integer, got {capacity!r}")
        self.capacity = int(capacity)
        self._depth = (self.capacity - 1).bit_length()  # levels below the root
        self._offset = 1 << self._depth
        self._tree = np.zeros(2 * self._offset, np.float64)  # node 0 unused
        # Row k of this view is (node 2k, node 2k+1): both children of node k in one gather.
        self._children = self._tree.reshape(-1, 2)
        self._max = 0.0

    @property
    def total(self) -> float:
        """Sum of all leaves."""
        return float(self._tree[1])

    @property
    def max(self) -> float:
        """Largest value ever written to a leaf (a running maximum; 0.0 before the first update).

        It never decreases, even when that leaf is later lowered: this is the "maximal priority
        seen so far" that PER gives new transitions.
        """
        return self._max

    def __getitem__(self, indices: np.ndarray) -> np.ndarray:
        """Leaf values at ``indices`` (float64)."""
        return self._tree[self._offset + np.asarray(indices)]

    def update(self, indices: np.ndarray, values: np.ndarray) -> None:
        """Set leaves ``indices`` to ``values`` and refresh their ancestors.

        If an index appears more than once in one call, the value at its last occurrence wins
        (as if the updates were applied one by one in order). Values must be finite and >= 0.
        """
        indices = np.asarray(indices, np.int64).reshape(-1)
        values = np.asarray(values, np.float64).reshape(-1)
        if indices.shape != values.shape:
            raise ValueError(f"update: {indices.size} indices but {values.size} values")
        if indices.size == 0:
            return
        if indices.min() < 0 or indices.max() >= self.capacity:
            raise ValueError(f"update: indices must lie in [0, {self.capacity})")
        if not np.all(np.isfinite(values) & (values >= 0)):
            raise ValueError("update: values must be finite and >= 0")
        # numpy does not promise which write wins for repeated fancy-index assignment, so keep
        # the last occurrence explicitly: the first occurrence in the reversed arrays
        # (np.unique's return_index uses a stable sort, so that is well defined).
        indices, first = np.unique(indices[::-1], return_index=True)
        values = values[::-1][first]
        node = indices + self._offset
        self._tree[node] = values
        for _ in range(self._depth):
            node >>= 1
            # Siblings share a parent, so `node` can repeat; every copy writes the same sum.
            children = self._children[node]
            self._tree[node] = children[:, 0] + children[:, 1]
        self._max = max(self._max, float(values.max()))

    def find(self, prefix_sums: np.ndarray) -> np.ndarray:
        """Leaf index for each prefix sum: the i with cum[i] <= s < cum[i] + leaf[i] (int64).

        Float rounding can push s to (or past) the total, or leave it beyond a subtree's sum
        after the subtractions on the way down. The descent therefore never enters a subtree
        whose sum is 0; such an s ends at the last positive leaf to its left. The result is
        always a leaf with a positive value (as long as the total is positive), so unfilled slots
        (value 0) and padding leaves are never returned.
        """
        s = np.array(prefix_sums, np.float64).reshape(-1)
        node = np.ones(s.shape, np.int64)
        for _ in range(self._depth):
            left = 2 * node
            left_sum = self._tree[left]
            go_right = (s >= left_sum) & (self._tree[left + 1] > 0)
            s = np.where(go_right, s - left_sum, s)
            node = left + go_right
        return node - self._offset

    def state_dict(self) -> dict[str, np.ndarray | float]:
        """Leaves and running max; internal nodes are rebuilt on load (identical sums)."""
        return {"leaves": self._tree[self._offset : self._offset + self.capacity].copy(), "max": self._max}

    def load_state_dict(self, d: Mapping[str, object]) -> None:
        _check_keys(d, {"leaves", "max"}, "SumTree.load_state_dict")
        leaves = np.asarray(d["leaves"], np.float64)
        if leaves.shape != (self.capacity,) or not np.all(np.isfinite(leaves) & (leaves >= 0)):
            raise ValueError(f"SumTree.load_state_dict: leaves must be {self.capacity} finite values >= 0")
        self._tree[:] = 0.0
        self._tree[self._offset : self._offset + self.capacity] = leaves
        # Level by level, bottom up: each parent is the sum of its two children, the same
        # float operation update() performs, so the rebuilt tree equals the saved one bit for bit.
        lo = self._offset
        while lo > 1:
            lo //= 2
            self._tree[lo : 2 * lo] = self._tree[2 * lo : 4 * lo : 2] + self._tree[2 * lo + 1 : 4 * lo : 2]
        self._max = float(d["max"])


class PrioritizedReplayBuffer:
    """Proportional prioritized replay (Schaul et al. 2016, "Prioritized Experience Replay").

    The sum tree stores p_i = (|td_i| + eps)^alpha (the exponent is applied on storage), so the
    sampling probability is P(i) = p_i / sum_k p_k. New transitions get the largest stored
    priority seen so far (1.0 before any update), so each is replayed at least once soon.

    Args:
        capacity: maximum number of transitions (ring buffer, oldest overwritten first).
        rng: the only source of randomness (stratified draws and uniform sampling).
        alpha: priority exponent (0 gives uniform sampling).
        eps: added to |td| so no transition's priority drops to 0; must be > 0.
        extra_fields: names of additional float32 scalar fields.
    """

    def __init__(
        self,
        capacity: int,
        rng: np.random.Generator,
        alpha: float,
        eps: float,
        extra_fields: Sequence[str] = (),
    ):
        if not alpha >= 0:
            raise ValueError(f"alpha must be >= 0, got {alpha!r}")
        if not eps > 0:
            raise ValueError(f"eps must be > 0, got {eps!r}")
        self.storage = ReplayBuffer(capacity, rng, extra_fields)
        self.tree = SumTree(capacity)
        self.rng = rng
        self.alpha = float(alpha)
        self.eps = float(eps)

    @property
    def capacity(self) -> int:
        return self.storage.capacity

    @property
    def fields(self) -> tuple[str, ...]:
        return self.storage.fields

    def __len__(self) -> int:
        return len(self.storage)

    def add(self, batch: Mapping[str, np.ndarray]) -> np.ndarray:
        """Append transitions (see :meth:`ReplayBuffer.add`) at the maximal priority seen so far."""
        idx = self.storage.add(batch)
        self.tree.update(idx, np.full(idx.shape, max(self.tree.max, 1.0)))
        return idx

    def sample(self, batch_size: int, beta: float) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """Stratified proportional sampling. Returns (indices, batch, weights).

        The total priority is cut into ``batch_size`` equal segments and one prefix sum is drawn
        uniformly in each, as in Schaul et al. (Appendix B.2.1). Importance weights are
        w_i = (N * P(i))^(-beta) divided by the largest w in this batch, so they lie in (0, 1]
        and only ever scale the loss down. (Schaul et al. normalise by max_i w_i; the batch
        maximum is the common choice that needs no min-tree; it changes the effective step size
        per batch by at most the ratio of the batch's to the buffer's smallest priority.)
        Weights are float32.
        """
        n = len(self)
        _check_batch_size(batch_size, n)
        if not beta >= 0:
            raise ValueError(f"sample: beta must be >= 0, got {beta!r}")
        total = self.tree.total
        prefix = (np.arange(batch_size) + self.rng.random(batch_size)) * (total / batch_size)
        indices = self.tree.find(prefix)  # positive leaves only, hence filled slots only
        probs = self.tree[indices] / total
        weights = (n * probs) ** -beta
        weights /= weights.max()
        return indices, self.storage.gather(indices), weights.astype(np.float32)

    def sample_uniform(self, batch_size: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Uniform sampling with replacement, ignoring priorities. Returns (indices, batch)."""
        return self.storage.sample(batch_size)

    def sample_recent(self, batch_size: int, window: int) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Uniform sampling among the ``window`` latest transitions, ignoring priorities (see
        :meth:`ReplayBuffer.sample_recent`)."""
        return self.storage.sample_recent(batch_size, window)

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Store p = (|td| + eps)^alpha for the sampled ``indices``.

        Indices may repeat (a transition sampled twice in a batch): the last occurrence wins,
        matching the order the batch was drawn in. td_errors must be finite.
        """
        indices = np.asarray(indices, np.int64).reshape(-1)
        td = np.asarray(td_errors, np.float64).reshape(-1)
        if indices.size and (indices.min() < 0 or indices.max() >= len(self)):
            raise ValueError(f"update_priorities: indices must lie in [0, {len(self)}) (filled slots)")
        if not np.all(np.isfinite(td)):
            raise ValueError("update_priorities: td_errors must be finite")
        self.tree.update(indices, (np.abs(td) + self.eps) ** self.alpha)

    def state_dict(self) -> dict[str, np.ndarray | int | float]:
        """Storage state, priorities of the filled slots, running max priority, alpha and eps."""
        tree = self.tree.state_dict()
        d: dict[str, np.ndarray | int | float] = dict(self.storage.state_dict())
        d["priorities"] = tree["leaves"][: len(self)]  # unfilled slots are 0 by construction
        d["max_priority"] = tree["max"]
        d["alpha"], d["eps"] = self.alpha, self.eps
        return d

    def load_state_dict(self, d: Mapping[str, object]) -> None:
        """Restore from :meth:`state_dict`; alpha and eps must match (stored priorities depend on them)."""
        own = {"priorities", "max_priority", "alpha", "eps"}
        for key in ("alpha", "eps"):
            if key in d and float(d[key]) != getattr(self, key):
                raise ValueError(f"load_state_dict: saved {key}={float(d[key])}, this buffer has {getattr(self, key)}")
        _check_keys(d, own | self.storage._state_keys(), "load_state_dict")
        priorities = np.asarray(d["priorities"], np.float64)
        size = int(d["size"])
        if priorities.shape != (size,):
            raise ValueError(f"load_state_dict: priorities has shape {priorities.shape}, expected {(size,)}")
        leaves = np.zeros(self.capacity)
        leaves[:size] = priorities
        # Validate everything before changing anything, so a bad dict leaves the buffer intact.
        tree = SumTree(self.capacity)
        tree.load_state_dict({"leaves": leaves, "max": float(d["max_priority"])})
        self.storage.load_state_dict({k: v for k, v in d.items() if k not in own})
        self.tree = tree


class UniformReplay(ReplayBuffer):
    """Uniform replay behind prioritized replay's interface, for the no-PER ablation: ``sample``
    gives no importance weights and priorities are ignored."""

    def sample(self, batch_size: int, beta: float = 0.0) -> tuple[np.ndarray, dict[str, np.ndarray], None]:
        indices, batch = super().sample(batch_size)
        return indices, batch, None

    def update_priorities(self, indices: np.ndarray, td_errors: np.ndarray) -> None:
        """Uniform replay keeps no priorities."""
