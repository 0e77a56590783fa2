# The config this results folder was produced with (workflow/config.yaml after profile and
# command-line overrides). Written by workflow/scripts/write_config.py; do not edit.
grid_size: 16
collision_penalty: 1.0
goal_reward: 1.0
step_penalty: 0.01
max_steps: 80
total_steps: 600000
n_envs: 16
gamma: 0.95
learning_rate: 0.0005
batch_size: 64
buffer_size: 50000
learning_starts: 1000
train_frequency: 4
target_update_steps: 100
n_step: 1
double_dqn: false
epsilon_start: 1.0
epsilon_end: 0.05
exploration_fraction: 0.2
max_grad_norm: 10.0
td_loss: squared
device: cpu
checkpoint_every: 20000
final_eval_tasks: 300
eval_every: 4000
eval_tasks: 100
train_map: fishbone
ars_weight: 0.1
ars_learning_rate: 0.0001
critic_learning_rate: 0.0005
ars_update_every: 8
ars_window: 4096
tau_min: 0.05
ars_reward: q_features
ars_reward_init: zero
ars_after_exploration: true
per_alpha: 0.6
per_beta_start: 0.4
per_eps: 1.0e-05
curriculum_stages: [blank, rectangular, fishbone]
curriculum_eval_every: 2000
curriculum_eval_tasks: 100
curriculum_threshold: 0.8
curriculum_restart_exploration: false
iddqn_weight: 0.1
count_beta: 0.01
eppe_weight: 0.1
eppe_adapt_every: 50
eppe_adapt_rate: 0.5
her_strategy: future
her_k: 4
her_reward: environment
her_collisions: keep
seeds: [0, 1, 2, 3, 4]
reference_methods: [her_dqn]
sensitivity_weights: [0.1, 0.3, 0.5]
eval_layouts: [fishbone, chevron, discrete_cross_aisle, diagonal_cross_aisle, flying_v, leaf]
rollout_episodes: 3
bootstrap_samples: 2000
smoothing_window: 100
results_dir: results
figures_dir: paper_figures
