# Overrides of workflow/config.yaml for the smoke profile: every rule runs, on toy sizes.
# The numbers mean nothing; the point is that the DAG runs end to end.
total_steps: 320         # environment steps per run (80 steps of the 4 copies): a few dozen gradient steps
n_envs: 4
learning_starts: 64
train_frequency: 4       # ~64 gradient steps per run, about as many as the smoke run made before the step clock
target_update_steps: 16  # the target network is refreshed a few times
buffer_size: 2000
ars_window: 256          # within the little the buffer holds
checkpoint_every: 100    # exercises checkpoint writing (three per run)
eval_every: 100          # three greedy evaluations per run, the points of fig_greedy_success
eval_tasks: 10
final_eval_tasks: 20
curriculum_eval_every: 100
curriculum_eval_tasks: 10
curriculum_threshold: 0.0  # advance at every evaluation: stage 2 after ~100 steps, stage 3 (fishbone) after ~200
seeds: [0, 1]            # two seeds: the smallest number for which intervals and verdicts are computed
reference_methods: [her_dqn]  # the reference method runs through the DAG too
sensitivity_weights: [0.1, 0.5]                # two weights keep every weight claim; 10 configurations, not 12
eval_layouts: [fishbone, chevron, leaf]        # the training map and two unseen ones (each evaluation job loads torch)
rollout_episodes: 1
bootstrap_samples: 200
smoothing_window: 5
results_dir: build/smoke/results
figures_dir: build/smoke/figures
