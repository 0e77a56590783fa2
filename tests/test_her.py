"""DQN with hindsight experience replay (clars.algos.her_dqn): relabelled transitions checked against the
environment itself, the goals HER draws, learning against DQN on a small room, resume, and the CLI."""

import json

import gymnasium
import numpy as np
import pytest
import torch
from runs import killed_after_first_checkpoint, metrics_without_wall

from clars.algos import METHODS, OWN_KEYS, REFERENCE_METHODS, dqn, her_dqn
from clars.config import load_config
from clars.envs.gridpath import AGENT
from clars.envs.layouts import make_tasks
from clars.envs.mapfile import write_map, write_tasks
from clars.tools.cli import main
from clars.training.collect import Collector
from clars.training.rundir import SUMMARY
from clars.training.setup import Stage, rewards_of
from clars.training.timing import Timers

RACKS = np.zeros((5, 5), bool)
RACKS[1, 1:4] = RACKS[3, 1:4] = True  # two rack rows: collisions with racks and with the map's edge


@pytest.fixture(scope="module")
def maps(tmp_path_factory):
    """A 5×5 blank room and the racks map, each with a fixed task set beside it."""
    folder = tmp_path_factory.mktemp("maps")
    for name, blocked in (("blank5", np.zeros((5, 5), bool)), ("racks5", RACKS)):
        write_map(folder / f"{name}.map", blocked)
        write_tasks(folder / f"{name}.tasks.csv", make_tasks(blocked, 100, np.random.default_rng(0)))
    return folder


def small_config(folder, *extra, train_map="blank5"):
    return load_config(overrides=[
        "grid_size=5", "max_steps=20", "n_envs=8", "learning_starts=100", "batch_size=32",
        "train_frequency=1", "target_update_steps=100", "learning_rate=0.002", "exploration_fraction=0.3",
        "final_eval_tasks=100", "eval_tasks=100", "eval_every=500", "checkpoint_every=100000",
        f"train_map={folder}/{train_map}.map", *extra])


def random_episodes(cfg, blocked, count):
    """Finished episodes of the training code's own collector acting at random (ε = 1)."""
    stage = Stage(0, "racks5", blocked, None)
    collector = Collector([stage], cfg, np.random.default_rng(1))
    q_net = lambda labels: torch.zeros(len(labels), 4)  # noqa: E731 - ε = 1 never reads it
    episodes = []
    while len(episodes) < count:
        episodes += collector.step(q_net, 1.0, Timers())
    return stage, episodes


def environment_gives(env, start, goal, actions, gamma):
    """What the gymnasium environment, set to ``goal``, gives from ``start`` for ``actions`` (at most
    the window's), until it ends: (n-step return, terminated, the agent's last cell, steps taken)."""
    env.reset(options={"start": tuple(start), "goal": tuple(goal)})  # a state the env refuses is an error
    total, terminated, cell, m = 0.0, False, start, 0
    for m, action in enumerate(actions, 1):
        labels, reward, terminated, _, _ = env.step(int(action))
        total += gamma ** (m - 1) * reward
        cell = np.argwhere(labels == AGENT)[0]
        if terminated:
            break
    return total, terminated, cell, m


def reward_values(rewards):
    """The environment's three rewards as it stores them (float32): collision, goal, move."""
    return np.float32(-rewards.collision_penalty), np.float32(rewards.goal_reward), np.float32(-rewards.step_penalty)


def gym_env(maps, cfg):
    return gymnasium.make("clars/GridPath-v0", map=str(maps / "racks5.map"), collision_penalty=cfg["collision_penalty"],
                          goal_reward=cfg["goal_reward"], step_penalty=cfg["step_penalty"], max_steps=100)


@pytest.mark.parametrize("n_step", [1, 3])
def test_a_relabelled_transition_is_what_the_environment_gives_for_its_goal(maps, n_step):
    """Every step of real episodes towards every cell they reached (the agent's own cell aside)."""
    cfg = small_config(maps, f"n_step={n_step}", train_map="racks5")
    _, episodes = random_episodes(cfg, RACKS, 30)
    env, rewards = gym_env(maps, cfg), rewards_of(cfg)
    first_steps = []
    for ep in episodes:
        cells = np.unique(ep.next_agent, axis=0)
        steps, goals = np.repeat(np.arange(len(ep)), len(cells)), np.tile(cells, (len(ep), 1))
        other = np.any(goals != ep.agent[steps], axis=1)  # a one-step collision leaves no other cell
        steps, goals = steps[other], goals[other]
        batch = her_dqn.relabelled(ep, steps, goals, RACKS, rewards, cfg["gamma"], n_step)
        for i, t in enumerate(steps):
            total, terminated, cell, m = environment_gives(env, ep.agent[t], goals[i], ep.action[t:t + n_step],
                                                           cfg["gamma"])
            assert batch["reward"][i] == pytest.approx(total, rel=1e-6, abs=1e-7)
            assert batch["done"][i] == terminated
            assert np.array_equal(batch["next_agent"][i], cell)
            assert batch["discount"][i] == pytest.approx(cfg["gamma"] ** m)
            first_steps.append(np.float32(environment_gives(env, ep.agent[t], goals[i], ep.action[t:t + 1], 1.0)[0]))
    # a collision, reaching the relabelled goal and an ordinary move were all among them
    assert set(first_steps) == set(reward_values(rewards))


@pytest.mark.parametrize("collisions", ["keep", "relabel"])
def test_hers_stored_transitions_are_the_environments(maps, collisions):
    cfg = small_config(maps, f"her_collisions={collisions}", train_map="racks5")
    stage, episodes = random_episodes(cfg, RACKS, 60)
    env, rewards = gym_env(maps, cfg), rewards_of(cfg)
    hindsight = her_dqn.Hindsight(stage, cfg, np.random.default_rng(2))
    kinds = []
    for ep in episodes:
        for batch in hindsight.transitions(ep):
            for i in range(len(batch["action"])):  # one step: the same cell and action give the same transition
                reward, terminated, cell, _ = environment_gives(env, batch["agent"][i], batch["goal"][i],
                                                                batch["action"][i:i + 1], cfg["gamma"])
                assert (batch["reward"][i], batch["done"][i]) == (np.float32(reward), terminated)
                assert np.array_equal(batch["next_agent"][i], cell)
                kinds.append(np.float32(reward))
    collision, goal, move = reward_values(rewards)
    assert goal in kinds and move in kinds
    assert (collision in kinds) == (collisions == "relabel")  # keep: a collision is never relabelled


def test_relabelling_with_the_episodes_own_goal_gives_its_own_transitions(maps):
    cfg = small_config(maps, train_map="racks5")
    stage, episodes = random_episodes(cfg, RACKS, 40)
    for n_step in (1, 3):
        for ep in episodes:
            own = ep.transitions(ep.reward, cfg["gamma"], n_step)
            steps = np.arange(len(ep))
            again = her_dqn.relabelled(ep, steps, np.repeat(ep.goal[None], len(ep), axis=0), RACKS,
                                       rewards_of(cfg), cfg["gamma"], n_step)
            for key, value in own.items():
                assert np.array_equal(again[key], value), key


def test_reward_only_keeps_the_real_episodes_end(maps):
    cfg = small_config(maps, "her_reward=reward_only", "her_k=8", train_map="racks5")
    stage, episodes = random_episodes(cfg, RACKS, 40)
    hindsight = her_dqn.Hindsight(stage, cfg, np.random.default_rng(3))
    rewards = rewards_of(cfg)
    for ep in episodes:
        own = ep.transitions(ep.reward, cfg["gamma"], 1)
        for batch in hindsight.transitions(ep):
            t = np.array([np.flatnonzero(np.all(ep.agent == a, axis=1) & (ep.action == b))[0]
                          for a, b in zip(batch["agent"], batch["action"], strict=True)])
            assert np.array_equal(batch["done"], own["done"][t])
            # the reward is still the environment's for the new goal
            assert set(np.unique(batch["reward"])) <= set(reward_values(rewards))
            assert np.array_equal(batch["reward"] == np.float32(rewards.goal_reward),
                                  np.all(batch["next_agent"] == batch["goal"], axis=1))


@pytest.mark.parametrize("strategy", ["future", "episode"])
def test_the_goals_are_cells_the_episode_reached_never_the_agents_own(maps, strategy):
    cfg = small_config(maps, train_map="racks5")
    _, episodes = random_episodes(cfg, RACKS, 60)
    rng = np.random.default_rng(4)
    for ep in episodes:
        collided = np.all(ep.agent == ep.next_agent, axis=1)  # a collision leaves the agent in place
        steps, goals = her_dqn.draw_goals(ep, collided, strategy, 4, False, rng)
        assert np.all(np.bincount(steps, minlength=len(ep)) <= 4)
        assert not np.any(collided[steps])  # keep: a collision is stored with its real goal only
        assert not np.any(np.all(goals == ep.agent[steps], axis=1))
        moved = ep.next_agent[~collided]
        for t, goal in zip(steps, goals, strict=True):
            candidates = ep.next_agent[t:][~collided[t:]] if strategy == "future" else moved
            assert np.any(np.all(candidates == goal, axis=1))


@pytest.mark.slow
def test_her_learns_a_small_room_at_least_as_well_as_dqn(maps, tmp_path):
    """The same seed and budget, short enough that DQN has not learned the room yet (seeds 0-2 at this
    config: DQN 0.15-0.30 greedy success on the room's 100 fixed tasks, HER 0.50-0.90; seed 0: 0.24, 0.90)."""
    cfg = small_config(maps, "total_steps=1600", "train_frequency=4", "eval_every=100000")
    plain = dqn.train(cfg, 0, tmp_path / "dqn")["final_eval"]["success_rate"]
    her = her_dqn.train(cfg, 0, tmp_path / "her")["final_eval"]["success_rate"]
    assert her >= plain and her >= 0.5


def test_a_resumed_her_run_ends_like_an_uninterrupted_one(maps, tmp_path, monkeypatch):
    """The goals come from the run's generator, which checkpoints keep."""
    cfg = small_config(maps, "total_steps=480", "learning_starts=20", "train_frequency=4", "checkpoint_every=160",
                       "eval_every=100", train_map="racks5")
    her_dqn.train(cfg, 1, tmp_path / "whole")
    killed_after_first_checkpoint(her_dqn.train, cfg, tmp_path / "cut", monkeypatch, seed=1)
    her_dqn.train(cfg, 1, tmp_path / "cut", resume=True)
    assert metrics_without_wall(tmp_path / "cut") == metrics_without_wall(tmp_path / "whole")
    model = "model.safetensors"
    assert (tmp_path / "cut" / model).read_bytes() == (tmp_path / "whole" / model).read_bytes()


def test_clars_train_her_dqn(tmp_path, capsys):
    out = tmp_path / "her"
    main(["train", "her_dqn", "--seed", "0", "--out", str(out), "--set", "total_steps=64", "--set", "n_envs=4",
          "--set", "learning_starts=16", "--set", "batch_size=8", "--set", "final_eval_tasks=10",
          "--set", "eval_tasks=10", "--set", "checkpoint_every=32", "--set", "her_k=2"])
    assert capsys.readouterr().out.startswith("her_dqn seed 0: 64 environment steps")
    summary = json.loads((out / SUMMARY).read_text())
    assert summary["method"] == "her_dqn" and summary["config"]["her_k"] == 2
    assert (out / "model.safetensors").exists()


def test_her_is_a_reference_method_not_one_of_the_papers():
    assert "her_dqn" in REFERENCE_METHODS and "her_dqn" not in METHODS
    assert set(OWN_KEYS["her_dqn"]) == {key for key in load_config() if key.startswith("her_")}
