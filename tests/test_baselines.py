"""Tests of the reward-shaping baselines: IDDQN's heuristic, the count bonus, EPPE's adaptive
components (exact values on hand-made episodes), and a short training run of each method."""

import gc
import io
import json
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from clars.algos import count_dqn, dqn, eppe_dqn, iddqn
from clars.config import load_config
from clars.envs.gridpath import Rewards, _transition
from clars.envs.mapfile import load_map
from clars.io import METRICS, metrics_lines
from clars.training.collect import Episode
from clars.training.learner import QLearner
from clars.training.rundir import to_numpy, to_tensors

WALLED = np.zeros((4, 4), bool)
WALLED[1, 2] = True  # one obstacle between the agent's row and the goal


def stage(blocked):
    return SimpleNamespace(map_id=0, name="test", blocked=blocked)  # the shapings read only .blocked


def episode(path, actions, goal, reward=None, success=False):
    """An episode along the cells of ``path`` (T + 1 cells) with the given T actions."""
    path = np.array(path, np.int16)
    T = len(path) - 1
    reward = np.full(T, -0.01, np.float32) if reward is None else np.asarray(reward, np.float32)
    return Episode(map_id=0, goal=np.array(goal, np.int16), agent=path[:-1], action=np.array(actions),
                   reward=reward, next_agent=path[1:], terminated=success, success=success)


def checkpointed(state):
    """A shaping state as a resumed run gets it back: through torch.save and a weights-only load."""
    buffer = io.BytesIO()
    torch.save(to_tensors(state), buffer)
    buffer.seek(0)
    return to_numpy(torch.load(buffer, weights_only=True))


# ---- IDDQN -------------------------------------------------------------------------------------


def test_iddqn_crowding_counts_walls_and_map_edge():
    assert iddqn.crowding(WALLED).tolist() == [
        [0.5, 0.25, 0.5, 0.5],
        [0.25, 0.25, 0.0, 0.5],  # (1, 2) is the obstacle itself
        [0.25, 0.0, 0.25, 0.25],
        [0.5, 0.25, 0.25, 0.5],
    ]


def test_iddqn_step_toward_goal_next_to_a_wall():
    shaping = iddqn.Heuristic(stage(WALLED), {"iddqn_weight": 0.3})
    # (1,0) → (1,1): one step closer to the goal (1,3), onto a cell with one wall neighbour;
    # then a move right into the wall: no progress, same crowded cell.
    ep = episode([(1, 0), (1, 1), (1, 1)], [3, 3], goal=(1, 3))
    np.testing.assert_allclose(shaping.reward(ep), [0.3 * (0.5 - 0.125), 0.3 * (0 - 0.125)], rtol=1e-6)


def test_iddqn_step_away_into_a_corner():
    shaping = iddqn.Heuristic(stage(WALLED), {"iddqn_weight": 0.1})
    ep = episode([(0, 1), (0, 0)], [2], goal=(1, 3))  # d 3 → 4, two of four neighbours off the map
    np.testing.assert_allclose(shaping.reward(ep), [0.1 * (-0.5 - 0.25)], rtol=1e-6)


def test_iddqn_shaping_is_bounded_by_its_weight_on_every_transition():
    _, blocked = load_map("fishbone")
    free = np.argwhere(~blocked).astype(np.int16)
    goal = free[len(free) // 2]
    agent = np.repeat(free, 4, axis=0)
    actions = np.tile(np.arange(4), len(free))
    next_agent, *_ = _transition(blocked, agent, goal, actions, Rewards())
    ep = Episode(0, goal, agent, actions, np.zeros(len(agent), np.float32), next_agent, False, False)
    r = iddqn.Heuristic(stage(blocked), {"iddqn_weight": 0.5}).reward(ep)
    assert np.abs(r).max() <= 0.5 and r.dtype == np.float32
    assert np.all(r[np.all(agent == next_agent, axis=1)] <= 0)  # a collision is never rewarded


# ---- Count-based DQN ---------------------------------------------------------------------------


def test_count_bonus_falls_with_visits_and_persists_across_episodes():
    beta = 0.2
    shaping = count_dqn.CountBonus(stage(WALLED), {"count_beta": beta})
    back_and_forth = [(0, 0), (0, 1), (0, 0), (0, 1)]  # the start is a visit too
    first = shaping.reward(episode(back_and_forth, [3, 2, 3], goal=(3, 3)))
    np.testing.assert_allclose(first, beta / np.sqrt([1, 2, 2]), rtol=1e-6)
    again = shaping.reward(episode(back_and_forth, [3, 2, 3], goal=(3, 3)))
    np.testing.assert_allclose(again, beta / np.sqrt([3, 4, 4]), rtol=1e-6)
    other_goal = shaping.reward(episode(back_and_forth, [3, 2, 3], goal=(3, 0)))  # another state
    np.testing.assert_allclose(other_goal, beta / np.sqrt([1, 2, 2]), rtol=1e-6)
    assert shaping.counts.sum() == 12 and shaping.after_episode(None, None) == {"count_states_seen": 4}


def test_count_bonus_of_a_collision_counts_the_state_again():
    shaping = count_dqn.CountBonus(stage(WALLED), {"count_beta": 0.1})
    np.testing.assert_allclose(shaping.reward(episode([(1, 1), (1, 1)], [3], goal=(1, 3))), [0.1 / np.sqrt(2)])


def test_count_bonus_matches_a_step_by_step_counter():
    rng = np.random.default_rng(1)
    blocked = np.zeros((5, 5), bool)
    shaping = count_dqn.CountBonus(stage(blocked), {"count_beta": 0.1})
    counts = {}
    for _ in range(5):
        path = rng.integers(0, 5, size=(rng.integers(2, 40), 2))
        goal = tuple(rng.integers(0, 5, size=2))
        expected = []
        for t, cell in enumerate(map(tuple, path)):
            counts[cell, goal] = counts.get((cell, goal), 0) + 1
            if t:
                expected.append(0.1 / np.sqrt(counts[cell, goal]))
        np.testing.assert_allclose(shaping.reward(episode(path, np.zeros(len(path) - 1, int), goal)), expected,
                                   rtol=1e-6)


def test_count_state_survives_a_checkpoint():
    shaping = count_dqn.CountBonus(stage(WALLED), {"count_beta": 0.1})
    shaping.reward(episode([(0, 0), (0, 1)], [3], goal=(3, 3)))
    restored = count_dqn.CountBonus(stage(WALLED), {"count_beta": 0.1})
    restored.load_state_dict(checkpointed(shaping.state_dict()))
    ep = episode([(0, 0), (0, 1)], [3], goal=(3, 3))
    assert restored.reward(ep).tolist() == shaping.reward(ep).tolist()


# ---- EPPE-DQN ----------------------------------------------------------------------------------

EPPE = {"eppe_weight": 0.3, "eppe_adapt_every": 4, "eppe_adapt_rate": 0.5, "learning_rate": 0.001}


def test_eppe_components_and_initial_equal_weights():
    shaping = eppe_dqn.AdaptiveComponents(stage(WALLED), EPPE)
    np.testing.assert_allclose(shaping.weights, [0.1, 0.1, 0.1])
    # right toward (1,3) next to the wall, then down (a turn, one step farther) into open space
    ep = episode([(1, 0), (1, 1), (2, 1)], [3, 1], goal=(1, 3))
    parts = eppe_dqn.components(ep, shaping.crowding)
    np.testing.assert_allclose(parts, [[1, -0.25, 0], [-1, 0, -1]])
    np.testing.assert_allclose(shaping.reward(ep), 0.1 * parts.sum(axis=1), rtol=1e-6)


def test_eppe_correlations():
    sums = np.array([[1.0, 5, 4], [2, 5, 3], [3, 5, 2]])
    np.testing.assert_allclose(eppe_dqn.correlations(sums, np.array([0.0, 1, 2])), [1, 0, -1], atol=1e-12)
    np.testing.assert_allclose(eppe_dqn.correlations(sums, np.ones(3)), [0, 0, 0])


def test_eppe_weights_move_toward_the_correlated_component():
    learner = QLearner(load_config(overrides=["grid_size=7"]), "cpu")
    blank = np.zeros((7, 7), bool)
    shaping = eppe_dqn.AdaptiveComponents(stage(blank), EPPE)
    for k in range(1, 5):  # k steps right toward (3,6) in open space, extrinsic return k: only progress varies
        path = [(3, c) for c in range(1, k + 2)]
        log = shaping.after_episode(episode(path, [3] * k, goal=(3, 6), reward=[1.0] * k), learner)
    e = np.exp(EPPE["eppe_adapt_rate"])
    np.testing.assert_allclose(shaping.weights, 0.3 * np.array([e, 1, 1]) / (e + 2))
    assert shaping.weights.sum() == pytest.approx(0.3)
    assert log["eppe_w_progress"] == pytest.approx(0.3 * e / (e + 2), abs=1e-6)
    assert log["eppe_lr"] == EPPE["learning_rate"] and shaping.filled == 0  # no success: full learning rate


@pytest.mark.parametrize("successes, factor", [(0, 1.0), (2, 0.55), (4, 0.1)])
def test_eppe_learning_rate_falls_with_success_within_bounds(successes, factor):
    shaping = eppe_dqn.AdaptiveComponents(stage(WALLED), EPPE)
    learner = QLearner(load_config(overrides=[f"grid_size={WALLED.shape[0]}"]), "cpu")
    for i in range(4):
        shaping.after_episode(episode([(0, 0), (0, 1)], [3], goal=(0, 1), success=i < successes), learner)
    assert shaping.lr == pytest.approx(EPPE["learning_rate"] * factor)
    # the rate the Q-network's optimizer now steps with
    assert {group["lr"] for group in learner.optimizer.param_groups} == {shaping.lr}


def test_eppe_state_survives_a_checkpoint():
    shaping = eppe_dqn.AdaptiveComponents(stage(WALLED), EPPE)
    eps = [episode([(0, 0), (0, 1), (1, 1)][: n + 1], [3, 1][:n], goal=(3, 3), reward=[n] * n) for n in (1, 2, 1, 2, 2)]
    learner = QLearner(load_config(overrides=[f"grid_size={WALLED.shape[0]}"]), "cpu")
    for ep in eps:
        shaping.after_episode(ep, learner)
    restored = eppe_dqn.AdaptiveComponents(stage(WALLED), EPPE)
    restored.load_state_dict(checkpointed(shaping.state_dict()))
    for ep in eps:
        assert restored.after_episode(ep, learner) == shaping.after_episode(ep, learner)
        assert restored.reward(ep).tolist() == shaping.reward(ep).tolist()


# ---- training runs -----------------------------------------------------------------------------

TINY = ["total_steps=64", "n_envs=4", "learning_starts=16", "batch_size=8", "train_frequency=4",
        "final_eval_tasks=10", "eval_tasks=10", "checkpoint_every=32", "eppe_adapt_every=5"]
EXTRA_KEYS = {iddqn: set(), count_dqn: {"count_states_seen"},
              eppe_dqn: {"eppe_w_progress", "eppe_w_safety", "eppe_w_smoothness", "eppe_lr"}}
WEIGHT_KEY = {iddqn: "iddqn_weight", count_dqn: "count_beta", eppe_dqn: "eppe_weight"}


def metrics(out):
    """The run's metrics lines without their wall times, the one key that may differ between runs."""
    lines = [json.loads(line) for line in metrics_lines(out)]
    return [{k: v for k, v in line.items() if k != "wall"} for line in lines]


@pytest.mark.parametrize("method", [iddqn, count_dqn, eppe_dqn], ids=lambda m: m.__name__)
def test_training_smoke(method, tmp_path):
    cfg = load_config(overrides=TINY)
    summary = method.train(cfg, 0, tmp_path)
    for name in (METRICS, "summary.json", "model.safetensors"):
        assert (tmp_path / name).exists()
    assert not (tmp_path / "checkpoint.pt").exists()
    lines = metrics(tmp_path)
    assert [line["episode"] for line in lines] == list(range(1, summary["episodes"] + 1))
    assert lines[-1]["env_steps"] <= summary["env_steps"] >= cfg["total_steps"]
    assert summary["method"] == method.__name__.split(".")[-1] and summary["final_eval"]["n_tasks"] == 10
    for line in lines:
        assert EXTRA_KEYS[method] <= set(line)
        # the shaping actually used stays within its weight per step
        assert abs(line["return_total"] - line["return_ex"]) <= cfg[WEIGHT_KEY[method]] * line["length"] + 1e-5
    if method is eppe_dqn:
        assert all(0.1 * cfg["learning_rate"] <= line["eppe_lr"] <= cfg["learning_rate"] for line in lines)


class Interrupted(Exception):
    pass


@pytest.mark.parametrize("method, shaping", [(count_dqn, count_dqn.CountBonus),
                                             (eppe_dqn, eppe_dqn.AdaptiveComponents)], ids=["count", "eppe"])
def test_resume_reproduces_an_uninterrupted_run(method, shaping, tmp_path):
    cfg = load_config(overrides=[*TINY, "total_steps=160"])  # checkpoints at 32, 64, ... steps
    method.train(cfg, 0, tmp_path / "straight")

    class Crashing(shaping):
        """Stops the run at the first episode that ends after its first checkpoint."""

        def after_episode(self, episode, learner):
            if (tmp_path / "resumed" / "checkpoint.pt").exists():
                raise Interrupted
            return super().after_episode(episode, learner)

    with pytest.raises(Interrupted):
        dqn.train(cfg, 0, tmp_path / "resumed", shaping=Crashing)
    gc.collect()  # close the interrupted run's metrics file, as a killed process would
    assert (tmp_path / "resumed" / "checkpoint.pt").exists()
    method.train(cfg, 0, tmp_path / "resumed", resume=True)
    assert metrics(tmp_path / "resumed") == metrics(tmp_path / "straight")

