"""The ``clars`` command's user-facing errors: one line naming the file or key, exit status 2."""

import argparse

import numpy as np
import pytest

import clars
from clars.config import load_config
from clars.envs import mapfile
from clars.envs.layouts import DEFAULT_SIZE, LAYOUTS, TASK_SEED
from clars.tools.cli import main, parser

LEAF = LAYOUTS["leaf"](DEFAULT_SIZE)
TINY = ["--set", "total_steps=12", "--set", "n_envs=2", "--set", "final_eval_tasks=4"]


def exit_2(argv, capsys, *needles):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    err = capsys.readouterr().err
    assert exit_info.value.code == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err


def test_unknown_set_key_lists_the_valid_keys(tmp_path, capsys):
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--set", "epsiodes=5"], capsys,
           "unknown key 'epsiodes'", "total_steps", "learning_rate")
    assert not (tmp_path / "r").exists()


def test_bad_set_value_names_the_key_and_the_rule(tmp_path, capsys):
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--set", "gamma=1.5"], capsys,
           "gamma", "maximum")


def test_unknown_method_is_rejected(tmp_path, capsys):
    exit_2(["train", "ppo", "--seed", "0", "--out", str(tmp_path / "r")], capsys, "invalid choice", "clars_dqn")


@pytest.mark.parametrize("argv, needle", [
    (["train", "dqn", "--seed", "-1"], "argument --seed: -1 is not from 0 to 4294967295"),
    (["train", "dqn", "--seed", str(2**70)], "is not from 0 to"),  # numpy and torch take 32 bits
    (["train", "dqn", "--seed", "one"], "'one' is not an integer"),
    (["train", "dqn", "--seed", "0", "--threads", "0"], "argument --threads: 0 is not at least 1"),
    (["evaluate", "--checkpoint", "r", "--map", "blank", "--n-tasks", "2", "--seed", "-1"], "argument --seed"),
    (["record", "--checkpoint", "r", "--map", "blank", "--seed", "-1"], "argument --seed"),
    (["evaluate", "--checkpoint", "r", "--map", "blank", "--n-tasks", "10001"], "--n-tasks: 10001 is not from 1 to"),
    (["bench", "--steps", "0"], "argument --steps: 0 is not at least 1"),  # 0 once meant the default
    (["bench", "--repeats", "0"], "argument --repeats: 0 is not at least 1"),
])
def test_an_integer_out_of_its_range_is_a_usage_error(tmp_path, capsys, argv, needle):
    exit_2([*argv, "--out", str(tmp_path / "r")], capsys, needle)
    assert not (tmp_path / "r").exists()


def test_a_seeds_range_is_the_config_schemas(tmp_path, capsys):
    config = tmp_path / "seeds.yaml"
    config.write_text(f"seeds: [0, {2**32}]\n")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(config)], capsys,
           "seeds.yaml: seeds.1:")
    exit_2(["train", "dqn", "--seed", str(2**32), "--out", str(tmp_path / "r")], capsys, f"to {2**32 - 1}")


def test_switches_belong_to_clars_dqn_only(tmp_path, capsys):
    exit_2(["train", "dqn", "--no-per", "--seed", "0", "--out", str(tmp_path / "r"), *TINY], capsys, "--no-per")


def test_missing_and_malformed_config_files(tmp_path, capsys):
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(tmp_path / "no.yaml")],
           capsys, "no.yaml", "no such config file")
    bad = tmp_path / "bad.yaml"
    bad.write_text("total_steps: [1,\n")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(bad)], capsys,
           "bad.yaml", "not valid YAML")


def test_a_config_file_replaces_only_the_defaults_it_names(tmp_path, capsys):
    partial = tmp_path / "partial.yaml"
    partial.write_text("gamma: 0.9\nars_weight: 0.3\n")
    cfg = load_config(partial, ["ars_weight=0.5"])
    assert cfg == {**load_config(), "gamma": 0.9, "ars_weight": 0.5}
    partial.write_text("gamma: 0.9\ngama: 0.8\n")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(partial)], capsys,
           "partial.yaml", "unknown key 'gama'")
    partial.write_text("gamma: 2\n")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(partial)], capsys,
           "partial.yaml: gamma:")
    assert not (tmp_path / "r").exists()


def test_check_map_on_a_malformed_map(tmp_path, capsys):
    bad = tmp_path / "bad.map"
    bad.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n")
    exit_2(["check-map", str(bad)], capsys, "bad.map:6", "x")


def test_check_map_writes_a_maps_task_set_once(tmp_path, capsys):
    """--write-tasks draws a task set that `read_tasks` accepts for the map (cells free, shortest
    lengths right), the same bytes for the same seed, and never replaces one."""
    path, tasks = tmp_path / "mine.map", tmp_path / "mine.tasks.csv"
    mapfile.write_map(path, LEAF)
    main(["check-map", str(path), "--write-tasks", "40"])
    assert capsys.readouterr().out.splitlines()[1] == f"{tasks}: 40 tasks (seed {TASK_SEED})"
    assert len(mapfile.read_tasks(tasks, LEAF)) == 40
    drawn = tasks.read_bytes()
    exit_2(["check-map", str(path), "--write-tasks", "40", "--seed", "1"], capsys, "mine.tasks.csv: exists already")
    assert tasks.read_bytes() == drawn
    tasks.unlink()
    main(["check-map", str(path), "--write-tasks", "40"])
    assert tasks.read_bytes() == drawn
    big = tmp_path / "big.map"
    mapfile.write_map(big, np.zeros((129, 4), dtype=bool))
    exit_2(["check-map", str(big), "--write-tasks", "5"], capsys, "big.map: a 129x4 map is larger than any run")
    assert not (tmp_path / "big.tasks.csv").exists()


def test_training_on_a_map_without_its_task_set_stops_before_it_trains(tmp_path, capsys):
    path = tmp_path / "mine.map"
    mapfile.write_map(path, LEAF)
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), *TINY, "--set", "learning_starts=4",
           "--set", f"train_map={path}"],
           capsys, "mine.tasks.csv: no such file", f"clars check-map {path} --write-tasks")
    assert not (tmp_path / "r").exists()


def test_a_curriculum_must_end_at_the_map_the_run_is_judged_on(tmp_path, capsys):
    exit_2(["train", "clars_dqn", "--seed", "0", "--out", str(tmp_path / "r"), *TINY, "--set", "learning_starts=4",
            "--set", "train_map=leaf"], capsys, "curriculum_stages ends at 'fishbone' but train_map is 'leaf'",
           "end curriculum_stages at 'leaf'")
    assert not (tmp_path / "r").exists()


def test_check_map_refuses_a_map_over_the_size_limit(tmp_path, capsys):
    huge = tmp_path / "huge.map"
    huge.write_text("type octile\nheight 100000\nwidth 100000\nmap\n" + "." * 100000 + "\n")
    exit_2(["check-map", str(huge)], capsys, "huge.map:3", "over the size limit")


def test_out_that_is_a_file(tmp_path, capsys):
    taken = tmp_path / "taken"
    taken.write_text("not a run folder\n")
    quick = [*TINY, "--set", "learning_starts=0"]
    exit_2(["train", "dqn", "--seed", "0", "--out", str(taken), *quick], capsys, "taken: is a file, not a folder")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(taken / "run"), *quick], capsys, "run: cannot be made")
    assert taken.read_text() == "not a run folder\n"


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0 and capsys.readouterr().out == f"clars {clars.__version__}\n"


def test_help_texts(capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "``" not in capsys.readouterr().out  # the module docstring is the help: no RST markup
    commands = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    for name in ("record", "check-map", "replay"):
        assert commands[name].description, name
        assert all(action.help for action in commands[name]._actions), name  # every option says what it does


def test_a_map_of_the_wrong_size_for_training(tmp_path, capsys):
    small = tmp_path / "small.map"
    small.write_text("type octile\nheight 2\nwidth 3\nmap\n...\n...\n")
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--set", f"train_map={small}"], capsys,
           "small.map", "2x3")


def test_train_then_evaluate_from_the_command_line(tmp_path, capsys):
    main(["train", "clars_dqn", "--no-cl", "--seed", "0", "--out", str(tmp_path / "r"), *TINY])
    out, err = capsys.readouterr()
    assert "greedy on fishbone" in out
    # 12 steps, fewer than learning_starts: a run without a gradient step says so, in one line.
    assert err.count("\n") == 1 and "warning: total_steps (12) is less than learning_starts" in err, err
    main(["evaluate", "--checkpoint", str(tmp_path / "r"), "--map", "leaf", "--out", str(tmp_path / "leaf.json")])
    assert (tmp_path / "leaf.json").exists() and "leaf: SR" in capsys.readouterr().out


def test_a_config_too_large_for_memory_is_one_line_naming_the_file(tmp_path, capsys):
    config = tmp_path / "big.yaml"
    config.write_text(f"buffer_size: {10**15}\n")  # a petabyte of replay: beyond any address space
    exit_2(["train", "dqn", "--seed", "0", "--out", str(tmp_path / "r"), "--config", str(config)], capsys,
           "big.yaml: not enough memory for this config", "buffer_size")
    assert not (tmp_path / "r").exists()
