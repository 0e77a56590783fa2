"""What users run on methods and finished runs: the CLI, evaluation of a run folder, rerun
recordings and replays, the benchmark, the SB3 peer check and TensorBoard curves."""
