"""The gymnasium environment: API conformance, determinism, rewards, tasks, rendering, and the
batched form's equivalence with single environments (Minigrid's tests/test_envs.py is the model)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import clars  # noqa: F401 - registers clars/GridPath-v0
from clars.envs.gridpath import AGENT, GOAL, OBSTACLE, GridPathEnv, Rewards, TaskError, TaskSampler, VecGridPath
from clars.envs.layouts import DEFAULT_SIZE, LAYOUTS
from clars.envs.mapfile import MAPS_DIR, load_map
from clars.training.nets import build_labels, labels_on_map


@pytest.mark.parametrize("layout", list(LAYOUTS))
def test_check_env_every_layout(layout):
    env = gym.make("clars/GridPath-v0", map=layout).unwrapped
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)


def test_make_accepts_a_path():
    env = gym.make("clars/GridPath-v0", map=str(MAPS_DIR / "leaf.map"))
    obs, _ = env.reset(seed=1)
    assert obs.shape == (DEFAULT_SIZE, DEFAULT_SIZE) and obs.dtype == np.int8


def rollout(env, seed, actions):
    obs, _ = env.reset(seed=seed)
    frames = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(a)
        frames.append(obs)
        frames.append(np.array([reward, terminated, truncated]))
        if terminated or truncated:
            obs, _ = env.reset()
            frames.append(obs)
    return frames


def test_same_seed_same_resets_and_rollouts():
    actions = np.random.default_rng(0).integers(4, size=200)
    a = rollout(GridPathEnv("rectangular"), 7, actions)
    b = rollout(GridPathEnv("rectangular"), 7, actions)
    c = rollout(GridPathEnv("rectangular"), 8, actions)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(np.array_equal(x, y) for x, y in zip(a, c, strict=False))


def test_observation_is_the_label_matrix():
    env = GridPathEnv("fishbone")
    bottom_centre = (DEFAULT_SIZE - 1, DEFAULT_SIZE // 2)  # the P&D aisle, free in every layout
    obs, _ = env.reset(options={"start": bottom_centre, "goal": (0, 0)})
    assert obs[bottom_centre] == AGENT and obs[0, 0] == GOAL
    assert np.array_equal(obs == OBSTACLE, env.blocked)
    assert set(np.unique(obs)) <= {0, 1, 2, 3}


def test_rewards_and_termination():
    rewards = Rewards(collision_penalty=2.0, goal_reward=3.0, step_penalty=0.5)
    env = GridPathEnv("blank", max_steps=3, **vars(rewards))
    env.reset(options={"start": (0, 0), "goal": (0, 2)})
    assert env.step(0)[1:4] == (-2.0, True, False)  # off the top edge: collision, agent stays
    assert np.array_equal(env.agent, [0, 0])
    env.reset(options={"start": (0, 0), "goal": (0, 2)})
    assert env.step(3)[1:4] == (-0.5, False, False)
    _, reward, terminated, truncated, info = env.step(3)
    assert (reward, terminated, truncated, info["success"]) == (3.0, True, False, True)
    env.reset(options={"start": (5, 5), "goal": (0, DEFAULT_SIZE - 1)})
    for _ in range(2):
        assert env.step(1)[3] is False
    assert env.step(1)[2:4] == (False, True)  # truncated at max_steps


def test_moving_into_an_obstacle_is_a_collision():
    env = GridPathEnv("fishbone")
    free = ~env.blocked
    r, c = np.argwhere(free[:, :-1] & env.blocked[:, 1:])[0]  # a free cell with an obstacle to its right
    goal = next(tuple(cell) for cell in np.argwhere(free) if tuple(cell) != (r, c))
    env.reset(options={"start": (r, c), "goal": goal})
    obs, reward, terminated, _, info = env.step(3)
    assert (reward, terminated, info["collision"]) == (-1.0, True, True)
    assert obs[r, c] == AGENT


@pytest.mark.parametrize("options, problem", [
    ({"start": (0, 0), "goal": (0, 0)}, "same cell"),
    ({"start": (-1, 0), "goal": (0, 1)}, "outside"),
    ({"start": (0, 0), "goal": (DEFAULT_SIZE, 1)}, "outside"),
    ({"start": (0, 0)}, "both"),
])
def test_fixed_task_is_validated(options, problem):
    with pytest.raises(TaskError, match=problem):
        GridPathEnv("blank").reset(options=options)


def test_fixed_task_on_an_obstacle_is_rejected():
    env = GridPathEnv("fishbone")
    wall = tuple(int(x) for x in np.argwhere(env.blocked)[0])
    free = tuple(int(x) for x in np.argwhere(~env.blocked)[0])
    with pytest.raises(TaskError, match="obstacle"):
        env.reset(options={"start": wall, "goal": free})


@pytest.mark.parametrize("action", [4, -1, 1.5, "up", None])
def test_bad_action_is_a_clear_error(action):
    env = GridPathEnv("blank")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be"):
        env.step(action)


def test_random_tasks_are_valid_and_cover_the_free_cells():
    blocked = GridPathEnv("fishbone").blocked
    starts, goals = TaskSampler(blocked).sample(np.random.default_rng(0), 20000)
    assert not blocked[starts[:, 0], starts[:, 1]].any() and not blocked[goals[:, 0], goals[:, 1]].any()
    assert not np.all(starts == goals, axis=1).any()
    assert len({tuple(s) for s in starts}) == (~blocked).sum()  # every free cell can be a start


def test_tasks_stay_inside_one_connected_region():
    blocked = np.zeros((3, 5), bool)
    blocked[:, 2] = True  # two regions of 6 cells
    starts, goals = TaskSampler(blocked).sample(np.random.default_rng(1), 500)
    assert np.array_equal(starts[:, 1] < 2, goals[:, 1] < 2)


def test_render_modes():
    env = GridPathEnv("rectangular", render_mode="rgb_array")
    env.reset(seed=3)
    image = env.render()
    assert image.shape == (DEFAULT_SIZE * 16, DEFAULT_SIZE * 16, 3) and image.dtype == np.uint8
    env = GridPathEnv("rectangular", render_mode="ansi")
    env.reset(seed=3)
    text = env.render()
    assert text.count("A") == 1 and text.count("G") == 1 and len(text.splitlines()) == DEFAULT_SIZE


def test_batched_env_matches_single_envs_step_for_step():
    """N copies stepped together equal N single environments given the same tasks and actions,
    including the final transition of each episode and the auto-reset that follows."""
    n, blocked = 12, GridPathEnv("fishbone").blocked
    rng = np.random.default_rng(5)
    vec = VecGridPath(blocked, n, np.random.default_rng(9), max_steps=15)
    vec.reset()
    singles = [GridPathEnv("fishbone", max_steps=15) for _ in range(n)]
    for i, env in enumerate(singles):
        env.reset(options={"start": vec.agent[i], "goal": vec.goal[i]})
    for _ in range(120):
        actions = rng.integers(4, size=n)
        step = vec.step(actions)
        for i, env in enumerate(singles):
            obs, reward, terminated, truncated, info = env.step(int(actions[i]))
            assert np.array_equal(env.agent, step.next_agent[i])
            assert (reward, terminated, truncated, info["success"]) == (
                step.reward[i], step.terminated[i], step.truncated[i], step.success[i])
            if terminated or truncated:  # the vec env has already drawn this copy's next task
                env.reset(options={"start": vec.agent[i], "goal": vec.goal[i]})
            labels = build_labels(torch.from_numpy(vec.blocked.astype(np.int8)[None]), torch.zeros(n, dtype=torch.long),
                                  torch.from_numpy(vec.agent), torch.from_numpy(vec.goal))  # what the learner sees
            assert np.array_equal(env._obs(), labels[i].numpy())


def test_labels_on_one_map_are_the_learners_labels_with_a_shared_goal_broadcast():
    _, blocked = load_map("fishbone")
    agents, goals = TaskSampler(blocked).sample(np.random.default_rng(0), 50)
    learner = build_labels(torch.from_numpy(blocked.astype(np.int8)[None]), torch.zeros(50, dtype=torch.long),
                           torch.from_numpy(agents), torch.from_numpy(goals))
    assert torch.equal(labels_on_map(blocked, agents, goals), learner)
    one_goal = labels_on_map(blocked, agents, goals[0])
    assert torch.equal(one_goal, labels_on_map(blocked, agents, np.tile(goals[0], (50, 1))))
    assert (one_goal == GOAL).sum() == (agents != goals[0]).any(1).sum()  # the agent's code covers a goal it stands on
