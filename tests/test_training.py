"""The training loops: the ARS meta-gradient against its closed form, the curriculum's stage rule,
learning on a small map, determinism, resume, the ablation switches and failure modes."""

import functools
import gzip
import json

import numpy as np
import pytest
import safetensors.torch
import torch
from runs import Interrupt, killed_after_first_checkpoint, metrics_without_wall

from clars import algos
from clars.algos import CLARS_PARTS, METHODS, OWN_KEYS, PIPELINE_KEYS, REFERENCE_METHODS, clars_dqn, dqn, keys_not_read
from clars.algos.clars_dqn import ARS, Switches, behaviour_centred, critic_loss, meta_gradient_loss
from clars.config import load_config
from clars.envs.layouts import make_tasks
from clars.envs.mapfile import write_map, write_tasks
from clars.io import METRICS, METRICS_PARTIAL, gzip_bytes, metrics_lines
from clars.training import learner
from clars.training.collect import Episode
from clars.training.curriculum import Curriculum
from clars.training.learner import Clock, QLearner, n_step_returns
from clars.training.nets import GridCNN
from clars.training.rewards import STORED_AS, cnn_reward
from clars.training.rundir import SUMMARY, RunDir, TrainingError, safetensors_bytes
from clars.training.setup import Stage

TINY = ["total_steps=96", "n_envs=4", "learning_starts=16", "batch_size=8", "train_frequency=4",
        "final_eval_tasks=10", "eval_tasks=10", "eval_every=40", "checkpoint_every=32", "curriculum_eval_every=24",
        "curriculum_eval_tasks=10", "ars_update_every=2"]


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
        "train_frequency=1", "target_update_steps=100", "learning_rate=0.002", "exploration_fraction=0.3",
        "final_eval_tasks=100", "eval_tasks=100", "eval_every=500", "checkpoint_every=100000",
        f"train_map={folder}/blank5.map",
        f"curriculum_stages=[{folder}/blank5.map]", *extra])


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


def test_the_td_loss_and_r_etas_initialisation_are_config_options():
    """The learning study's candidates are keys, not patches of the code: td_loss is loss (15)'s
    penalty on a TD error, ars_reward_init how r_η's output layer starts."""
    td = torch.tensor([0.5, -2.0])
    assert QLearner(load_config(), "cpu").penalty(td).tolist() == [0.25, 4.0]
    huber = QLearner(load_config(overrides=["td_loss=huber"]), "cpu")
    assert huber.penalty(td).tolist() == [0.125, 1.5]  # ½x² inside ±1, |x| − ½ outside
    for init in ("zero", "default"):
        cfg = load_config(overrides=["ars_reward=network", f"ars_reward_init={init}"])
        r_eta = ARS(cfg, "cpu", GridCNN(16, 16, 4), Clock(cfg)).r_eta
        output = r_eta.head[-1].weight
        assert (output.abs().min() > 0) if init == "default" else not output.any()


def test_a_higher_advantage_raises_that_actions_intrinsic_reward():
    torch.manual_seed(0)
    r_eta = cnn_reward(5)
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


def test_the_stored_intrinsic_reward_has_zero_mean_under_the_behaviour_policy():
    torch.manual_seed(0)
    r, q, epsilon = torch.rand(5, 4) * 2 - 1, torch.randn(5, 4), 0.3
    centred = torch.stack([behaviour_centred(r, q, torch.full((5,), a), epsilon) for a in range(4)], 1)
    policy = torch.full((5, 4), epsilon / 4)
    policy[torch.arange(5), q.argmax(1)] += 1 - epsilon
    torch.testing.assert_close((policy * centred).sum(1), torch.zeros(5), atol=1e-6, rtol=0)
    # a constant added to every action's r_η (what (13) leaves free) changes nothing
    torch.testing.assert_close(behaviour_centred(r + 0.7, q, torch.zeros(5, dtype=torch.long), epsilon),
                               behaviour_centred(r, q, torch.zeros(5, dtype=torch.long), epsilon))


def test_w_r_in_reaches_the_q_target():
    cfg = load_config(overrides=TINY)
    ars = ARS(cfg, "cpu", GridCNN(5, 5, 4), Clock(cfg))
    episode = Episode(map_id=0, goal=np.array([0, 0]), agent=np.zeros((3, 2), np.int16), action=np.zeros(3, np.int64),
                      reward=np.array([-0.01, -0.01, 1.0], np.float32), next_agent=np.zeros((3, 2), np.int16),
                      terminated=True, success=True, extras={"r_in": np.array([0.2, -0.4, 0.6], np.float32)})
    stored = episode.transitions(episode.reward, 0.5, 2, **ars.stored(episode))
    np.testing.assert_allclose(stored["r_in"], [0.2 - 0.5 * 0.4, -0.4 + 0.5 * 0.6, 0.6])  # summed like r_ex
    batch = {key: torch.from_numpy(np.ascontiguousarray(value)) for key, value in stored.items()}
    ars.shape(batch)
    expected = stored["reward"] + cfg["ars_weight"] * stored["r_in"]
    np.testing.assert_allclose(batch["reward"].numpy(), expected, rtol=1e-6)


# ---- n-step targets


def test_n_step_returns_of_a_terminated_and_a_truncated_episode():
    reward = np.array([1.0, 2.0, 3.0, 4.0], np.float32)
    summed, last, done, discount = n_step_returns(reward, True, 3, 0.5)
    np.testing.assert_allclose(summed, [1 + 1 + 0.75, 2 + 1.5 + 1, 3 + 2, 4])
    assert last.tolist() == [2, 3, 3, 3] and done.tolist() == [False, True, True, True]
    np.testing.assert_allclose(discount, [0.125, 0.125, 0.25, 0.5])
    _, _, done, _ = n_step_returns(reward, False, 3, 0.5)
    assert not done.any()  # a time limit is not an end: the last states still bootstrap


# ---- curriculum (section 3.3)


def test_curriculum_advances_exactly_when_the_threshold_is_met():
    stages = [Stage(i, name, np.zeros((2, 2), bool), None) for i, name in enumerate(["a", "b", "c"])]
    scripted = iter([0.79, 0.8, 0.5, 0.95])
    asked = []

    def evaluate(stage):
        asked.append(stage.name)
        return next(scripted)

    curriculum = Curriculum(stages, eval_every=10, threshold=0.8, evaluate=evaluate)
    clock = Clock({})
    for episode in range(1, 51):  # episodes of 3 steps: due at the first episode end past 10, 20, ...
        clock.episode, clock.env_steps = episode, 3 * episode
        curriculum.after_episode(clock)
    assert asked == ["a", "a", "b", "b"]  # steps 12, 21, 30, 42; none once on the last stage
    assert [(c["env_steps"], c["map"]) for c in curriculum.changes] == [(21, "b"), (42, "c")]
    assert curriculum.stage.name == "c"


# ---- learning, determinism, resume


@pytest.mark.slow
def test_dqn_learns_a_small_blank_map(small_maps, tmp_path):
    summary = dqn.train(small_config(small_maps, "total_steps=4000"), 0, tmp_path / "run")
    assert summary["final_eval"]["success_rate"] >= 0.8


@pytest.mark.slow
def test_ars_learns_no_worse_than_without_it_and_pays_nothing_for_living(small_maps, tmp_path):
    """The failure this guards against: a learned r_η that saturates at the greedy action makes
    every step pay more than λ3, so wandering to the time limit beats the goal. Judged on the
    greedy evaluations of the run's second half, steadier than the last one alone. At 10x the
    default α_η, so that r_η moves far within this short run."""
    cfg = small_config(small_maps, "total_steps=4000", "ars_weight=0.5", "ars_learning_rate=0.0001")

    def late(run):
        lines = [json.loads(line) for line in metrics_lines(run)]
        rates = [line["greedy_success_rate"] for line in lines if "greedy_success_rate" in line]
        return lines[len(lines) // 2:], np.mean(rates[len(rates) // 2:])

    clars_dqn.train(cfg, 0, tmp_path / "ars", switches=Switches(cl=False))
    clars_dqn.train(cfg, 0, tmp_path / "plain", switches=Switches(ars=False, cl=False))
    (lines, with_ars), (_, without) = late(tmp_path / "ars"), late(tmp_path / "plain")
    assert with_ars >= max(0.7, without - 0.1)
    intrinsic = sum(line["return_total"] - line["return_ex"] for line in lines)  # Σ w·r_in over the steps
    assert intrinsic / sum(line["length"] for line in lines) <= 0.5 * cfg["step_penalty"]  # never a bonus for living


@pytest.mark.parametrize("train", [dqn.train, clars_dqn.train])
def test_same_seed_same_metrics(small_maps, tmp_path, train):
    cfg = small_config(small_maps, "total_steps=400", "learning_starts=20", "train_frequency=4", "eval_every=100")
    train(cfg, 3, tmp_path / "a")
    train(cfg, 3, tmp_path / "b")
    train(cfg, 4, tmp_path / "c")
    assert metrics_without_wall(tmp_path / "a") == metrics_without_wall(tmp_path / "b")
    assert metrics_without_wall(tmp_path / "a") != metrics_without_wall(tmp_path / "c")


@pytest.mark.parametrize("train", [dqn.train, clars_dqn.train])
def test_resume_after_a_kill_ends_like_an_uninterrupted_run(small_maps, tmp_path, monkeypatch, train):
    two_stages = f"curriculum_stages=[{small_maps}/blank5.map, {small_maps}/racks5.map]"
    cfg = small_config(small_maps, "total_steps=800", "learning_starts=20", "checkpoint_every=160", "train_frequency=4",
                       "eval_every=100", "curriculum_eval_every=80", "curriculum_threshold=0.0", two_stages,
                       f"train_map={small_maps}/racks5.map")
    whole = train(cfg, 1, tmp_path / "whole")

    saved = []
    original = RunDir.save_checkpoint

    def save_then_die(self, parts, rng, cfg):
        original(self, parts, rng, cfg)
        saved.append(parts["clock"].env_steps)
        if len(saved) == 2:
            raise Interrupt  # killed right after the second checkpoint, with metrics written past it

    monkeypatch.setattr("clars.training.rundir.RunDir.save_checkpoint", save_then_die)
    with pytest.raises(Interrupt):
        train(cfg, 1, tmp_path / "cut")
    assert not (tmp_path / "cut" / SUMMARY).exists() and not (tmp_path / "cut" / METRICS).exists()
    (tmp_path / "cut" / METRICS_PARTIAL).unlink()  # the checkpoint alone is enough to resume
    monkeypatch.setattr("clars.training.rundir.RunDir.save_checkpoint", original)
    resumed = train(cfg, 1, tmp_path / "cut", resume=True)

    assert metrics_without_wall(tmp_path / "cut") == metrics_without_wall(tmp_path / "whole")
    assert resumed["final_eval"] == whole["final_eval"]
    model = "model.safetensors"
    assert (tmp_path / "cut" / model).read_bytes() == (tmp_path / "whole" / model).read_bytes()
    assert resumed.get("stage_changes") == whole.get("stage_changes")


# Valid values, each unlike the default, for every key that only one method reads.
OTHER_VALUES = {"iddqn_weight": 0.4, "eppe_weight": 0.3, "eppe_adapt_every": 3, "eppe_adapt_rate": 0.2,
                "count_beta": 0.2, "ars_weight": 0.5, "ars_learning_rate": 0.01, "critic_learning_rate": 0.01,
                "ars_update_every": 1, "ars_window": 32, "tau_min": 0.3, "ars_reward": "oracle",
                "ars_reward_init": "default", "ars_after_exploration": True, "per_alpha": 0.9, "per_beta_start": 0.1,
                "per_eps": 0.1, "curriculum_stages": ["blank", "fishbone"], "curriculum_eval_every": 8,
                "curriculum_eval_tasks": 3, "curriculum_threshold": 0.0, "curriculum_restart_exploration": True,
                "her_strategy": "episode", "her_k": 2, "her_reward": "reward_only", "her_collisions": "relabel",
                "seeds": [5], "reference_methods": ["her_dqn"], "sensitivity_weights": [0.2], "eval_layouts": ["leaf"],
                "rollout_episodes": 2,
                "bootstrap_samples": 10, "smoothing_window": 3, "results_dir": "elsewhere", "figures_dir": "elsewhere"}


def test_other_value_table_covers_every_key_a_run_may_not_read():
    assert set(OTHER_VALUES) == {*PIPELINE_KEYS, *(key for keys in OWN_KEYS.values() for key in keys)}


@pytest.mark.parametrize(("method", "off"), [*((m, ()) for m in (*METHODS, *REFERENCE_METHODS)),
                                             *(("clars_dqn", (p,)) for p in CLARS_PARTS)])
def test_a_run_reads_none_of_the_keys_it_is_said_not_to(tmp_path, method, off):
    """What lets the pipeline keep a run when only a workflow key, a key of another method or of a
    switched-off part changes (clars.algos.keys_not_read)."""
    train = algos.module(method).train
    if off:
        switches = Switches(**{part: False for part in off})
        train = functools.partial(train, switches=switches)
    cfg = load_config(overrides=TINY)
    ignored = keys_not_read(method, off)
    changed = {**cfg, **{k: OTHER_VALUES[k] for k in ignored}}
    assert any(changed[k] != cfg[k] for k in ignored)
    train(cfg, 0, tmp_path / "default")
    train(changed, 0, tmp_path / "changed")
    assert metrics_without_wall(tmp_path / "changed") == metrics_without_wall(tmp_path / "default")
    model = "model.safetensors"
    assert (tmp_path / "changed" / model).read_bytes() == (tmp_path / "default" / model).read_bytes()


# ---- every method file and switch runs; failure modes


@pytest.mark.parametrize("switches", [Switches(), Switches(ars=False), Switches(per=False), Switches(cl=False),
                                      Switches(False, False, False)])
def test_every_switch_trains(tmp_path, switches):
    cfg = load_config(overrides=TINY)
    summary = clars_dqn.train(cfg, 0, tmp_path / "run", switches=switches)
    assert summary["method"] == switches.name
    lines = [json.loads(line) for line in metrics_lines(tmp_path / "run")]
    assert len(lines) == summary["episodes"] and lines[-1]["env_steps"] <= summary["env_steps"] >= 96
    # r's weights under the name the config's r has (STORED_AS), and no other r's
    r_names = [name for name in STORED_AS.values() if name in summary["parameters"]]
    assert r_names == ([STORED_AS[cfg["ars_reward"]]] if switches.ars else [])
    assert summary["final_eval"]["map"] == "fishbone"


def test_a_nan_loss_stops_the_run_naming_the_episode(tmp_path, monkeypatch):
    def nan_loss(q_net, target_net, batch, double, weights=None, penalty=None):
        q = q_net(batch["obs"]).sum() * float("nan")
        return q, torch.zeros(len(batch["action"]))

    monkeypatch.setattr(learner, "td_loss", nan_loss)
    with pytest.raises(TrainingError, match=r"episode \d+: loss_q is nan"):
        dqn.train(load_config(overrides=TINY), 0, tmp_path / "run")


def test_a_finished_runs_metrics_are_its_lines_compressed_the_same_every_time(tmp_path):
    """The metrics file is gzip with no time stamp or name in its header, so the same lines give the
    same bytes (a pinned run's file does not change when it is written again), and it decompresses
    to the lines the run logged (the partial file it replaced is gone)."""
    cfg = load_config(overrides=TINY)
    dqn.train(cfg, 0, tmp_path / "run")
    data = (tmp_path / "run" / METRICS).read_bytes()
    lines = gzip.decompress(data).decode().splitlines(keepends=True)
    assert data == gzip_bytes("".join(lines)) and data[4:8] == bytes(4)  # bytes 4-7: gzip's time stamp
    assert [json.loads(line)["episode"] for line in lines] == list(range(1, len(lines) + 1))
    assert metrics_lines(tmp_path / "run") == [line.rstrip("\n") for line in lines]
    assert not (tmp_path / "run" / METRICS_PARTIAL).exists()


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


def test_a_checkpoint_of_another_method_is_one_clear_error(tmp_path, monkeypatch):
    killed_after_first_checkpoint(dqn.train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    with pytest.raises(TrainingError, match="checkpoint.pt: does not fit this run"):
        clars_dqn.train(load_config(overrides=TINY), 0, tmp_path / "run", resume=True)


def test_a_checkpoint_made_under_another_config_is_refused(tmp_path, monkeypatch):
    killed_after_first_checkpoint(dqn.train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    with pytest.raises(TrainingError, match=r"was made with gamma = 0.95 \(this run: 0.9\), total_steps = 96 "
                                            r"\(this run: 128\); delete it"):  # every changed key at once
        dqn.train(load_config(overrides=[*TINY, "total_steps=128", "gamma=0.9"]), 0, tmp_path / "run", resume=True)


def test_a_checkpoint_resumes_when_only_a_workflow_key_changed(tmp_path, monkeypatch):
    """Adding a seed to the workflow's config must not strand the runs it interrupted."""
    killed_after_first_checkpoint(dqn.train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    resumed = dqn.train(load_config(overrides=[*TINY, "seeds=[0, 1, 2, 3]", "eval_layouts=[leaf]"]), 0,
                        tmp_path / "run", resume=True)
    assert resumed["env_steps"] == load_config(overrides=TINY)["total_steps"]


@pytest.mark.parametrize("train, not_read", [
    (dqn.train, ["ars_learning_rate=0.001", "iddqn_weight=0.9", "curriculum_threshold=0.5"]),
    (functools.partial(clars_dqn.train, switches=Switches(ars=False)), ["ars_learning_rate=0.001", "tau_min=0.5"]),
], ids=["dqn", "clars_dqn_no_ars"])
def test_a_checkpoint_resumes_when_only_keys_the_run_never_reads_changed(tmp_path, monkeypatch, train, not_read):
    """Tuning ARS after a baseline's checkpoint was written must not strand that run (it reads no ARS key)."""
    killed_after_first_checkpoint(train, load_config(overrides=TINY), tmp_path / "run", monkeypatch)
    resumed = train(load_config(overrides=[*TINY, *not_read]), 0, tmp_path / "run", resume=True)
    assert resumed["env_steps"] == load_config(overrides=TINY)["total_steps"]


def test_the_saved_model_has_the_same_bytes_every_time():
    tensors = {"q.weight": torch.arange(6.0).view(2, 3), "q.bias": torch.ones(2)}
    metadata = {"method": "dqn", "grid_size": "16", "networks": "q"}
    files = {safetensors_bytes(tensors, metadata) for _ in range(20)}  # the library's own order varies
    assert len(files) == 1
    data = files.pop()
    header = json.loads(data[8 : 8 + int.from_bytes(data[:8], "little")])
    assert header["__metadata__"] == metadata
    assert torch.equal(safetensors.torch.load(data)["q.weight"], tensors["q.weight"])
