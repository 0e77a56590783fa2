"""ARS's options (`ars_reward`, `ars_after_exploration`), what every ARS run logs about its reward
(`r_spread`, `w_r_spread`), the curriculum's exploration restart, and that methods without ARS
still train exactly as the pinned runs did."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from runs import metrics_without_wall

from clars.algos import clars_dqn, dqn
from clars.algos.clars_dqn import ARS, Switches, meta_gradient_loss
from clars.config import load_config
from clars.io import metrics_lines
from clars.tools.evaluate import load_intrinsic
from clars.training.collect import Episode
from clars.training.learner import Clock
from clars.training.nets import GridCNN
from clars.training.rewards import OracleReward, QFeatureReward, spread
from clars.training.timing import cpu_model

REPO = Path(__file__).resolve().parents[1]
TINY = ["total_steps=400", "n_envs=4", "learning_starts=16", "batch_size=8", "train_frequency=4",
        "final_eval_tasks=10", "eval_tasks=10", "eval_every=100", "checkpoint_every=100000", "curriculum_eval_every=24",
        "curriculum_eval_tasks=10", "ars_update_every=2", "exploration_fraction=0.5", "train_map=blank"]


def random_labels(rng, n, size=16):
    labels = torch.zeros(n, size, size, dtype=torch.int8)
    cells = torch.from_numpy(rng.permutation(size * size)[: 2 * n].reshape(n, 2))
    rows = torch.arange(n)
    labels[rows, cells[:, 0] // size, cells[:, 0] % size] = 2  # the agent
    labels[rows, cells[:, 1] // size, cells[:, 1] % size] = 3  # the goal
    return labels


class KnownReward(torch.nn.Module):
    """r(s, a) = c_a + d(s) + b(s)·[a = a*(s)]: a per-action preference c, a per-state level d
    (no preference) and a per-state preference b for one action a*(s), all drawn from a seed."""

    def __init__(self, n, seed):
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        self.c = torch.rand(4, generator=g) * 0.4 - 0.2
        self.d = torch.rand(n, 1, generator=g)
        self.b = torch.rand(n, generator=g) * 0.5
        self.best = torch.randint(0, 4, (n,), generator=g)

    def forward(self, labels):
        r = self.c.expand(len(labels), 4) + self.d
        return r + self.b[:, None] * torch.nn.functional.one_hot(self.best, 4)


@pytest.mark.parametrize("seed", [0, 1])
def test_the_logged_spread_is_the_std_over_actions_of_a_known_reward(seed):
    n = 12
    cfg = load_config(overrides=[*TINY, "ars_after_exploration=false"])  # shaping from step 0: w_r_spread = w·r_spread
    ars = ARS(cfg, "cpu", GridCNN(16, 16, 4), Clock(cfg))
    known = ars.r_eta = KnownReward(n, seed)
    labels = random_labels(np.random.default_rng(seed), n)
    logged = ars.acting.compute(labels, torch.zeros(n, 4), torch.zeros(n, dtype=torch.long), 0.1)["r_spread"].numpy()
    # by hand: the per-state level d drops out; c and b's preference remain
    r = known.c.numpy()[None, :] + known.b.numpy()[:, None] * np.eye(4)[known.best.numpy()]
    np.testing.assert_allclose(logged, np.sqrt(((r - r.mean(1, keepdims=True)) ** 2).mean(1)), rtol=1e-5)
    # a reward without any preference has no spread, whatever its level
    assert spread(known.d.expand(n, 4)).abs().max() == 0
    episode = Episode(map_id=0, goal=np.zeros(2), agent=np.zeros((n, 2)), action=np.zeros(n, np.int64),
                      reward=np.zeros(n, np.float32), next_agent=np.zeros((n, 2)), terminated=False, success=False,
                      extras={"r_in": np.zeros(n, np.float32), "r_spread": logged})
    log = ars.after_episode(episode, learner=None)
    assert log["r_spread"] == pytest.approx(logged.mean(), abs=1e-6)
    assert log["w_r_spread"] == pytest.approx(cfg["ars_weight"] * logged.mean(), abs=1e-6)


def test_the_oracle_is_plus_one_at_q_s_greedy_action_and_minus_one_elsewhere():
    torch.manual_seed(0)
    q_net = GridCNN(16, 16, 4)
    labels = random_labels(np.random.default_rng(0), 20)
    r = OracleReward(q_net)(labels)
    greedy = q_net(labels).argmax(1)
    assert torch.equal(r.argmax(1), greedy) and torch.equal(r.sum(1), torch.full((20,), -2.0))
    assert list(OracleReward(q_net).parameters()) == []  # nothing to learn, nothing saved


def test_the_q_feature_reward_cannot_prefer_one_action_in_every_state_and_leaves_q_alone():
    torch.manual_seed(0)
    q_net = GridCNN(16, 16, 4)
    reward = QFeatureReward(q_net, momentum=1.0)  # μ = the last batch's mean feature
    labels = random_labels(np.random.default_rng(1), 64)
    torch.nn.init.normal_(reward.head.weight)
    reward.track(labels)
    pre_tanh = reward.head(reward.features(labels) - reward.mean)
    torch.testing.assert_close(pre_tanh.mean(0), torch.zeros(4), atol=1e-5, rtol=0)  # no per-action constant
    assert reward.head.bias is None
    batch = {"obs": labels, "action": torch.zeros(64, dtype=torch.long), "g_ex": torch.ones(64)}
    meta_gradient_loss(reward, q_net, torch.zeros(64), batch, tau=1.0).backward()
    assert reward.head.weight.grad.abs().sum() > 0
    assert all(p.grad is None for p in q_net.parameters())  # (13) reaches η only
    assert set(reward.state_dict()) == {"head.weight", "mean"}  # Q's weights are not saved with it


def lines(run):
    return [json.loads(line) for line in metrics_lines(run)]


def test_ars_after_exploration_shapes_and_learns_only_once_epsilon_is_at_its_floor(tmp_path):
    cfg = load_config(overrides=[*TINY, "ars_after_exploration=true", "ars_reward=q_features"])
    clars_dqn.train(cfg, 0, tmp_path / "run", switches=Switches(cl=False))
    start = cfg["exploration_fraction"] * cfg["total_steps"]
    before = [r for r in lines(tmp_path / "run") if r["env_steps"] < start]
    after = [r for r in lines(tmp_path / "run") if r["env_steps"] > start + 50]
    assert before and after
    assert all(r["w_r_in"] == 0 and r["w_r_spread"] == 0 and r["loss_eta"] is None for r in before)
    assert any(r["loss_critic"] is not None for r in before)  # V learns from the start
    assert all(r["loss_eta"] is not None for r in after)
    # a finished run's reward is read back as the same function of the state (record, figures, study)
    loaded = load_intrinsic(tmp_path / "run")
    assert isinstance(loaded, QFeatureReward) and loaded.head.weight.abs().sum() > 0
    labels = random_labels(np.random.default_rng(3), 8)
    with torch.inference_mode():
        assert loaded(labels).shape == (8, 4) and loaded(labels).abs().max() < 1


def test_restarting_exploration_sets_epsilon_back_at_each_stage_change(tmp_path):
    cfg = load_config(overrides=[*TINY, "curriculum_stages=[blank, rectangular]", "curriculum_threshold=0.0",
                                 "curriculum_restart_exploration=true", "train_map=rectangular"])
    summary = clars_dqn.train(cfg, 0, tmp_path / "run", switches=Switches(ars=False))
    [change] = summary["stage_changes"]
    clock = Clock(cfg)
    clock.env_steps = change["env_steps"]
    clock.restart_exploration()
    assert clock.epsilon == cfg["epsilon_start"]
    first_on_new_map = next(r for r in lines(tmp_path / "run") if r["stage"] == 2)
    assert first_on_new_map["epsilon"] > 0.9  # back near the start, although the old schedule was at ~0.5


@pytest.mark.parametrize(("run_id", "train"), [
    ("dqn", dqn.train),
    ("clars_dqn_no_ars", lambda cfg, seed, out: clars_dqn.train(cfg, seed, out, switches=Switches(ars=False))),
    ("clars_dqn", clars_dqn.train),
])
def test_training_still_starts_exactly_as_the_pinned_runs_did(tmp_path, monkeypatch, run_id, train):
    """The first 2400 environment steps of a pinned run (600 gradient steps), retrained from its own
    config, give the same metrics (apart from the wall clock). Float kernels differ between
    CPU models, and the pinned runs record theirs: elsewhere the bytes are not comparable."""
    pinned = REPO / "results" / "runs" / run_id / "seed0"
    summary = json.loads((pinned / "summary.json").read_text())
    if summary["versions"]["cpu"] != cpu_model():
        pytest.skip(f"the pinned runs were made on {summary['versions']['cpu']}, this is {cpu_model()}")
    cfg = load_config(REPO / "results" / "runs" / run_id / "config.yaml")
    monkeypatch.setattr(Clock, "done", property(lambda clock: clock.env_steps >= 2400))
    train(cfg, 0, tmp_path / "run")
    # the pinned runs were trained after r_spread and w_r_spread were added: they log every field, so all are compared
    retrained = metrics_without_wall(tmp_path / "run")
    reference = metrics_without_wall(pinned)[: len(retrained)]
    assert len(retrained) > 50 and retrained == reference
