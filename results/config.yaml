# The config this results folder was produced with (workflow/config.yaml after profile and
# command-line overrides). Written by workflow/scripts/write_config.py; do not edit.
grid_size: 16
collision_penalty: 1.0
goal_reward: 1.0
step_penalty: 0.01
max_steps: 80
episodes: 2000
n_envs: 16
gamma: 0.95
learning_rate: 0.0005
batch_size: 64
buffer_size: 50000
learning_starts: 500
update_every_episodes: 1
gradient_steps: 4
target_update_steps: 500
epsilon_start: 1.0
epsilon_end: 0.05
epsilon_fraction: 0.5
max_grad_norm: 10.0
device: cpu
checkpoint_every: 500
final_eval_tasks: 300
train_map: fishbone
ars_weight: 0.1
ars_learning_rate: 0.0001
critic_learning_rate: 0.0005
ars_every_episodes: 4
ars_steps: 2
tau_min: 0.05
recompute_intrinsic: false
per_alpha: 0.6
per_beta_start: 0.4
per_eps: 1.0e-05
curriculum_stages: [blank, rectangular, fishbone]
curriculum_eval_every: 100
curriculum_eval_tasks: 100
curriculum_threshold: 0.8
iddqn_weight: 0.1
count_beta: 0.01
eppe_weight: 0.1
eppe_adapt_every: 50
eppe_adapt_rate: 0.5
seeds: [0, 1, 2]
sensitivity_weights: [0.1, 0.3, 0.5]
eval_layouts: [fishbone, chevron, discrete_cross_aisle, diagonal_cross_aisle, flying_v, leaf]
rollout_episodes: 3
bootstrap_samples: 2000
smoothing_window: 100
results_dir: results
figures_dir: paper_figures
