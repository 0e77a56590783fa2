"""The learner of the pinned run, frozen: a short seeded run of every configuration the pipeline
trains gives the metrics and model bytes it gave when the pinned run's learner was frozen. A
change under clars/ (or to a default it reads) that moves one of them changes what main trains,
so the pinned runs would no longer be main's: undo the change, or retrain them and record anew.

Float kernels differ between CPU models, so the fingerprints are kept per CPU (tests/frozen.json,
by model name and torch's CPU capability); where this CPU has none, the bytes are not comparable
and the test skips. To record this CPU's, with the learner unchanged:

    .venv/bin/python tests/test_frozen.py
"""

import hashlib
import json
import sys
from pathlib import Path

import pytest
import torch

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "scripts"))
import pipeline  # noqa: E402
from staged import wave_config  # noqa: E402  (the config the staged run trains with)

from clars.algos import PIPELINE_KEYS  # noqa: E402
from clars.io import metrics_lines  # noqa: E402
from clars.training.rundir import MODEL  # noqa: E402
from clars.training.timing import cpu_model  # noqa: E402

FINGERPRINTS = Path(__file__).with_name("frozen.json")
# Small enough for seconds, with every part at work: ε reaches its floor at 200 steps (ARS's late
# start), the curriculum advances at each of its evaluations, HER relabels, EPPE adapts.
TINY = {"total_steps": 400, "n_envs": 4, "learning_starts": 16, "batch_size": 8, "final_eval_tasks": 10,
        "eval_tasks": 10, "eval_every": 100, "checkpoint_every": 100000, "curriculum_eval_every": 100,
        "curriculum_eval_tasks": 10, "curriculum_threshold": 0.0, "ars_update_every": 2,
        "exploration_fraction": 0.5, "buffer_size": 2000, "ars_window": 256, "eppe_adapt_every": 5}


RUNS = pipeline.all_runs(wave_config())


def this_cpu() -> str:
    return f"{cpu_model()} ({torch.backends.cpu.get_cpu_capability()})"


def fingerprint(run: pipeline.Run, out: Path) -> dict:
    """sha256 of the short run's metrics (less wall times) and of its model file."""
    from clars.tools.cli import main

    config = {k: v for k, v in wave_config().items() if k not in PIPELINE_KEYS}
    config_file = out.with_suffix(".yaml")
    config_file.write_text(pipeline.run_config_text({**config, **TINY}, run))  # as the pipeline writes it
    main(["train", *pipeline.train_args(run).split(), "--config", str(config_file), "--seed", "0", "--out", str(out),
          "--threads", "1"])
    lines = [{k: v for k, v in json.loads(line).items() if k != "wall"} for line in metrics_lines(out)]
    return {"metrics": hashlib.sha256(json.dumps(lines, sort_keys=True).encode()).hexdigest(),
            "model": hashlib.sha256((out / MODEL).read_bytes()).hexdigest(), "episodes": len(lines)}


@pytest.mark.parametrize("run_id", RUNS)
def test_every_configuration_trains_as_when_the_learner_was_frozen(run_id, tmp_path):
    recorded = json.loads(FINGERPRINTS.read_text()) if FINGERPRINTS.exists() else {}
    if this_cpu() not in recorded:
        pytest.skip(f"no fingerprints for {this_cpu()} in {FINGERPRINTS.name} (recorded on: {', '.join(recorded)})")
    assert run_id in recorded[this_cpu()], f"{run_id}: a configuration without a fingerprint; record them anew"
    assert fingerprint(RUNS[run_id], tmp_path / "run") == recorded[this_cpu()][run_id]


if __name__ == "__main__":
    import tempfile

    recorded = json.loads(FINGERPRINTS.read_text()) if FINGERPRINTS.exists() else {}
    with tempfile.TemporaryDirectory() as tmp:
        recorded[this_cpu()] = {run_id: fingerprint(run, Path(tmp) / run_id) for run_id, run in RUNS.items()}
    FINGERPRINTS.write_text(json.dumps(recorded, indent=2, sort_keys=True) + "\n")
    print(f"{FINGERPRINTS}: {len(RUNS)} configurations recorded for {this_cpu()}")
