"""The training loops: the ARS meta-gradient against its closed form, the curriculum's stage rule,
learning on a small map, determinism, resume, the ablation switches and failure modes."""

import json

import numpy as np
import pytest
import torch

from clars import clars_dqn, dqn
from clars.clars_dqn import Switches, critic_loss, intrinsic_reward_network, meta_gradient_loss
from clars.common import METRICS, SUMMARY, RunDir, Stage, TrainingError
from clars.config import load_config
from clars.curriculum import Curriculum
from clars.layouts import make_tasks
from clars.mapfile import write_map, write_tasks

TINY = ["episodes=24", "n_envs=4", "learning_starts=16", "batch_size=8", "gradient_steps=1",
        "final_eval_tasks=10", "checkpoint_every=8", "curriculum_eval_every=6", "curriculum_eval_tasks=10",
        "ars_every_episodes=2"]


@pytest.fixture(scope="module")
def small_maps(tmp_path_factory):
    """A 5×5 blank map and a 5×5 map with two rack rows, each with a fixed task set beside it."""
    folder = tmp_path_factory.mktemp("maps")
    blank = np.zeros((5, 5), bool)
    racks = blank.copy()
    racks[1, 1:4] = racks[3, 1:4] = True
    for name, blocked in (("blank5", blank), ("racks5", racks)):
        write_map(folder / f"{name}.map", blocked)
        write_tasks(folder / f"{name}.tasks.csv", make_tasks(blocked, 100, np.random.default_rng(0)))
    return folder


def small_config(folder, *extra):
    return load_config(overrides=[
        "grid_size=5", "max_steps=20", "n_envs=8", "learning_starts=100", "batch_size=32",
        "gradient_steps=4", "target_update_steps=100", "learning_rate=0.002", "epsilon_fraction=0.3",
        "final_eval_tasks=100", "checkpoint_every=100000", f"train_map={folder}/blank5.map",
        f"curriculum_stages=[{folder}/blank5.map]", *extra])


def metrics_without_wall(run):
    return [{k: v for k, v in json.loads(line).items() if k != "wall"} for line in (run / METRICS).open()]


# ---- ARS: equation (13)


class Table(torch.nn.Module):
    """A 'network' that returns one free parameter per (sample, action): its gradient is the
    gradient with respect to r_η(s, ·) itself."""

    def __init__(self, values):
        super().__init__()
        self.values = torch.nn.Parameter(torch.tensor(values, dtype=torch.float32))

    def forward(self, obs):
        return self.values


def test_meta_gradient_equals_the_closed_form_of_equation_13():
    q = torch.tensor([[1.0, 0.5, 0.0, -0.5], [0.2, 0.1, 0.4, 0.3], [0.0, 0.0, 0.0, 1.0]])
    r = [[0.1, -0.2, 0.3, 0.0], [0.5, 0.5, -0.5, 0.0], [-0.1, 0.2, 0.0, 0.4]]
    action = torch.tensor([0, 2, 1])
    g_ex, value, tau = torch.tensor([1.0, -0.5, 0.3]), torch.tensor([0.2, 0.1, 0.6]), 0.5
    batch = {"obs": torch.zeros(3, 5, 5), "action": action, "g_ex": g_ex}
    r_eta = Table(r)
    meta_gradient_loss(r_eta, lambda obs: q, value, batch, tau).backward()

    # Independently: J = mean_i π(a_i|s_i)·A_i·(r(s_i,a_i) − Σ_b π(b|s_i) r(s_i,b)), so
    # ∂J/∂r(s_i,b) = π(a_i|s_i)·A_i·(1[b = a_i] − π(b|s_i)) / N, and the loss is −J.
    pi = np.exp(q.numpy() / tau)
    pi /= pi.sum(1, keepdims=True)
    advantage = (g_ex - value).numpy()
    expected = np.zeros((3, 4))
    for i, a in enumerate(action.tolist()):
        for b in range(4):
            expected[i, b] = pi[i, a] * advantage[i] * ((b == a) - pi[i, b]) / 3
    np.testing.assert_allclose(r_eta.values.grad.numpy(), -expected, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(r_eta.values.grad.sum(1).numpy(), 0, atol=1e-7)  # zero-sum over actions


def test_a_higher_advantage_raises_that_actions_intrinsic_reward():
    torch.manual_seed(0)
    r_eta = intrinsic_reward_network(5)
    obs = torch.zeros(16, 5, 5, dtype=torch.int8)
    obs[torch.arange(16), torch.arange(16) % 5, 2] = 2  # agents in column 2, goal in a corner
    obs[:, 0, 0] = 3
    q = torch.zeros(16, 4)  # uniform π_τ
    batch = {"obs": obs, "action": torch.full((16,), 3), "g_ex": torch.ones(16)}
    optimizer = torch.optim.Adam(r_eta.parameters(), lr=1e-3)

    def relative():
        with torch.no_grad():
            r = r_eta(obs)
            return (r[:, 3] - r.mean(1)).mean().item()

    assert relative() == 0.0  # the zero-initialised output layer starts neutral
    for _ in range(20):
        optimizer.zero_grad()
        meta_gradient_loss(r_eta, lambda o: q, torch.zeros(16), batch, tau=1.0).backward()
        optimizer.step()
    assert relative() > 0.01


def test_critic_loss_is_smooth_l1_to_the_return():
    value, g_ex = torch.tensor([0.0, 2.0]), torch.tensor([0.5, 0.0])
    assert critic_loss(value, {"g_ex": g_ex}).item() == pytest.approx((0.5 * 0.25 + 1.5) / 2)


# ---- curriculum (section 3.3)


def test_curriculum_advances_exactly_when_the_threshold_is_met():
    stages = [Stage(i, name, np.zeros((2, 2), bool), None) for i, name in enumerate(["a", "b", "c"])]
    scripted = iter([0.79, 0.8, 0.5, 0.95])
    asked = []

    def evaluate(stage):
        asked.append(stage.name)
        return next(scripted)

    curriculum = Curriculum(stages, eval_every=10, threshold=0.8, evaluate=evaluate)
    for episode in range(1, 51):
        curriculum.after_episode(episode)
    assert asked == ["a", "a", "b", "b"]  # episodes 10, 20, 30, 40; none once on the last stage
    assert [(c["episode"], c["map"]) for c in curriculum.changes] == [(20, "b"), (40, "c")]
    assert curriculum.stage.name == "c"


# ---- learning, determinism, resume


def test_dqn_learns_a_small_blank_map(small_maps, tmp_path):
    summary = dqn.train(small_config(small_maps, "episodes=600"), 0, tmp_path / "run")
    assert summary["final_eval"]["success_rate"] >= 0.8


def test_clars_dqn_learns_a_small_blank_map(small_maps, tmp_path):
    summary = clars_dqn.train(small_config(small_maps, "episodes=600"), 0, tmp_path / "run")
    assert summary["final_eval"]["success_rate"] >= 0.8


@pytest.mark.parametrize("train", [dqn.train, clars_dqn.train])
def test_same_seed_same_metrics(small_maps, tmp_path, train):
    cfg = small_config(small_maps, "episodes=60", "learning_starts=20")
    train(cfg, 3, tmp_path / "a")
    train(cfg, 3, tmp_path / "b")
    train(cfg, 4, tmp_path / "c")
    assert metrics_without_wall(tmp_path / "a") == metrics_without_wall(tmp_path / "b")
    assert metrics_without_wall(tmp_path / "a") != metrics_without_wall(tmp_path / "c")


class Interrupt(Exception):
    pass


@pytest.mark.parametrize("train", [dqn.train, clars_dqn.train])
def test_resume_after_a_kill_ends_like_an_uninterrupted_run(small_maps, tmp_path, monkeypatch, train):
    two_stages = f"curriculum_stages=[{small_maps}/blank5.map, {small_maps}/racks5.map]"
    cfg = small_config(small_maps, "episodes=90", "learning_starts=20", "checkpoint_every=20",
                       "curriculum_eval_every=10", "curriculum_threshold=0.0", two_stages)
    whole = train(cfg, 1, tmp_path / "whole")

    saved = []
    original = RunDir.save_checkpoint

    def save_then_die(self, state, rng, cfg):
        original(self, state, rng, cfg)
        saved.append(state["episode"])
        if len(saved) == 2:
            raise Interrupt  # killed right after the second checkpoint, with metrics written past it

    monkeypatch.setattr("clars.common.RunDir.save_checkpoint", save_then_die)
    with pytest.raises(Interrupt):
        train(cfg, 1, tmp_path / "cut")
    assert not (tmp_path / "cut" / SUMMARY).exists() and not (tmp_path / "cut" / METRICS).exists()
    (tmp_path / "cut" / f"{METRICS}.partial").unlink()  # the checkpoint alone is enough to resume
    monkeypatch.setattr("clars.common.RunDir.save_checkpoint", original)
    resumed = train(cfg, 1, tmp_path / "cut", resume=True)

    assert metrics_without_wall(tmp_path / "cut") == metrics_without_wall(tmp_path / "whole")
    assert resumed["final_eval"] == whole["final_eval"]
    assert resumed.get("stage_changes") == whole.get("stage_changes")


# ---- every method file and switch runs; failure modes


@pytest.mark.parametrize("switches", [Switches(), Switches(ars=False), Switches(per=False), Switches(cl=False),
                                      Switches(False, False, False)])
def test_every_switch_trains(tmp_path, switches):
    cfg = load_config(overrides=TINY)
    summary = clars_dqn.train(cfg, 0, tmp_path / "run", switches=switches)
    assert summary["method"] == switches.name
    assert len((tmp_path / "run" / METRICS).read_text().splitlines()) == 24
    assert ("r_eta" in summary["parameters"]) == switches.ars
    assert summary["final_eval"]["map"] == "fishbone"


def test_recompute_intrinsic_switch_trains(tmp_path):
    summary = clars_dqn.train(load_config(overrides=[*TINY, "recompute_intrinsic=true"]), 0, tmp_path / "run")
    assert summary["config"]["recompute_intrinsic"] is True


def test_a_nan_loss_stops_the_run_naming_the_episode(tmp_path, monkeypatch):
    def nan_loss(q_net, target_net, batch, gamma, weights=None):
        q = q_net(batch["obs"]).sum() * float("nan")
        return q, torch.zeros(len(batch["action"]))

    monkeypatch.setattr(dqn, "td_loss", nan_loss)
    with pytest.raises(TrainingError, match=r"episode \d+: loss_q is nan"):
        dqn.train(load_config(overrides=TINY), 0, tmp_path / "run")


def test_a_finished_run_is_never_overwritten(tmp_path):
    cfg = load_config(overrides=TINY)
    dqn.train(cfg, 0, tmp_path / "run")
    before = (tmp_path / "run" / METRICS).read_bytes()
    with pytest.raises(TrainingError, match="already holds a finished run"):
        dqn.train(cfg, 0, tmp_path / "run")
    assert (tmp_path / "run" / METRICS).read_bytes() == before


def test_a_corrupt_checkpoint_is_one_clear_error(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "checkpoint.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(TrainingError, match="checkpoint.pt: not a readable clars checkpoint"):
        dqn.train(load_config(overrides=TINY), 0, tmp_path / "run", resume=True)


def killed_after_first_checkpoint(train, cfg, out, monkeypatch):
    """Run ``train`` until it has written its first checkpoint, then stop it as a kill would."""
    original = RunDir.save_checkpoint

    def save_then_die(self, state, rng, cfg):
        original(self, state, rng, cfg)
        raise Interrupt

    with monkeypatch.context() as patch:
        patch.setattr("clars.common.RunDir.save_checkpoint", save_then_die)
        with pytest.raises(Interrupt):
            train(cfg, 0, out)


def test_a_checkpoint_of_another_method_is_one_clear_error(tmp_path, monkeypatch):
    killed_after_first_checkpoint(dqn.train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    with pytest.raises(TrainingError, match="checkpoint.pt: does not fit this run"):
        clars_dqn.train(load_config(overrides=TINY), 0, tmp_path / "run", resume=True)


def test_a_checkpoint_made_under_another_config_is_refused(tmp_path, monkeypatch):
    killed_after_first_checkpoint(dqn.train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    with pytest.raises(TrainingError, match="was made with episodes = 24, this run has 30"):
        dqn.train(load_config(overrides=[*TINY, "episodes=30"]), 0, tmp_path / "run", resume=True)
