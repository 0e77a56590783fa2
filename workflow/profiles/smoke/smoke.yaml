# Overrides of workflow/config.yaml for the smoke profile: every rule runs, on toy sizes.
# The numbers mean nothing; the point is that the DAG runs end to end.
episodes: 30             # a few updates per run; CLARS-DQN still passes through its stages (see below)
n_envs: 4
learning_starts: 50
gradient_steps: 2
buffer_size: 2000
checkpoint_every: 10     # exercises checkpoint writing
final_eval_tasks: 20
curriculum_eval_every: 10
curriculum_eval_tasks: 10
curriculum_threshold: 0.0  # advance at every evaluation, so all three curriculum stages are trained on
seeds: [0, 1]            # two seeds: the smallest number for which intervals and verdicts are computed
sensitivity_weights: [0.1, 0.5]                # two weights keep every weight claim; 10 configurations, not 12
eval_layouts: [fishbone, chevron, leaf]        # the training map and two unseen ones (each evaluation job loads torch)
rollout_episodes: 1
bootstrap_samples: 200
smoothing_window: 5
results_dir: build/smoke/results
figures_dir: build/smoke/figures
