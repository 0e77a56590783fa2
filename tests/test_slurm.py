"""The SLURM pre-flight (workflow/slurm/run.py) without a SLURM: each fault is one line naming it,
found before anything is submitted. The real cluster is `workflow/slurm/local-cluster.sh smoke`."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "slurm"))
import run  # noqa: E402

PROFILE = yaml.safe_load(run.PROFILE.read_text(encoding="utf-8"))


def fake_slurm(ping="Slurmctld(primary) at head is UP", partitions="batch gpu batch", accounts="lab\nlab\n",
               ping_rc=0, sacctmgr_rc=0, min_job_age=300):
    """A stand-in for run.run: answers the SLURM commands the pre-flight asks."""
    config = f"MessageTimeout          = 10 sec\nMinJobAge               = {min_job_age} sec\n"
    answers = {"scontrol ping": (ping_rc, ping), "scontrol show": (0, config), "sinfo": (0, partitions),
               "sacctmgr": (sacctmgr_rc, accounts)}

    def answer(*cmd):
        rc, out = answers[cmd[0]] if cmd[0] != "scontrol" else answers[" ".join(cmd[:2])]
        return subprocess.CompletedProcess(cmd, rc, out if rc == 0 else "", "" if rc == 0 else out)
    return answer


@pytest.fixture
def env(monkeypatch):
    monkeypatch.setenv("SBATCH_ACCOUNT", "lab")
    monkeypatch.setenv("SBATCH_PARTITION", "batch")


def problem(**slurm):
    return run.problem(PROFILE, has_plugin=True, has_slurm=True, run=fake_slurm(**slurm), user="ana")


def test_a_cluster_with_the_partition_and_account_passes(env):
    assert problem() is None


def test_the_profile_takes_account_and_partition_from_the_environment(env):
    assert run.named(PROFILE, "slurm_account") == {"lab": "default-resources"}
    assert run.named(PROFILE, "slurm_partition") == {"batch": "default-resources"}


@pytest.mark.parametrize("var", ["SBATCH_ACCOUNT", "SBATCH_PARTITION"])
def test_an_unset_variable_is_named(env, monkeypatch, var):
    monkeypatch.delenv(var)
    assert problem() == (f"{var} is not set: workflow/profiles/slurm/profile.yaml (default-resources) takes the "
                         f"{var.removeprefix('SBATCH_').lower()} from it")


def test_a_missing_plugin_comes_first(monkeypatch):
    monkeypatch.delenv("SBATCH_ACCOUNT", raising=False)
    found = run.problem(PROFILE, has_plugin=False, has_slurm=False)
    assert "snakemake-executor-plugin-slurm" in found and "pip install -e '.[slurm]'" in found


def test_no_slurm_commands(env):
    assert "no SLURM commands" in run.problem(PROFILE, has_plugin=True, has_slurm=False)


def test_an_unreachable_controller(env):
    found = problem(ping_rc=1, ping="slurm_load_ctl_conf error: Unable to contact slurm controller (connect failure)")
    assert found == ("the SLURM controller does not answer: scontrol ping: "
                     "slurm_load_ctl_conf error: Unable to contact slurm controller (connect failure)")
    assert "does not answer" in problem(ping="Slurmctld(primary) at head is DOWN")


def test_an_unknown_partition_lists_the_known_ones(env, monkeypatch):
    monkeypatch.setenv("SBATCH_PARTITION", "bach")
    assert problem() == "unknown partition 'bach' (default-resources); this cluster has: batch, gpu"


def test_a_partition_of_one_rule_is_checked_too(env, monkeypatch):
    profile = {**PROFILE, "set-resources": {**PROFILE["set-resources"], "train": {"slurm_partition": "a100"}}}
    found = run.problem(profile, has_plugin=True, has_slurm=True, run=fake_slurm(), user="ana")
    assert found == "unknown partition 'a100' (set-resources: train); this cluster has: batch, gpu"


def test_an_account_that_is_not_the_users(env, monkeypatch):
    monkeypatch.setenv("SBATCH_ACCOUNT", "other")
    assert problem() == ("account 'other' (default-resources) is not one of ana's: lab "
                         "(sacctmgr show associations user=ana)")


def test_without_accounting_the_account_is_left_to_the_cluster(env, monkeypatch):
    monkeypatch.setenv("SBATCH_ACCOUNT", "other")
    assert problem(sacctmgr_rc=1, accounts="sacctmgr: error: ... accounting_storage/none") is None


def test_the_wrapper_says_one_line_and_exits_2():
    env = {k: v for k, v in os.environ.items() if not k.startswith("SBATCH_")}
    env["PATH"] = str(Path(sys.executable).parent)  # no SLURM commands on it
    out = subprocess.run([sys.executable, "workflow/slurm/run.py", "-n"], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 2 and out.stdout == ""
    assert len(out.stderr.splitlines()) == 1 and out.stderr.startswith("run.py: ")
    assert "Traceback" not in out.stderr


def test_squeue_status_needs_finished_jobs_kept_longer_than_a_status_interval(env):
    assert PROFILE["slurm-status-command"] == "squeue"
    assert problem(min_job_age=181) is None
    assert problem(min_job_age=60) == ("MinJobAge is 60 s here: a finished job leaves squeue before the plugin's next "
                                       "status check (up to 180 s apart); set slurm-status-command: sacct in "
                                       "workflow/profiles/slurm/profile.yaml")
