$schema: "https://json-schema.org/draft/2020-12/schema"
description: CLARS reproduction config (workflow/config.yaml); every key is required.
type: object
additionalProperties: false
definitions:
  pos_int: {type: integer, minimum: 1}
  nonneg_int: {type: integer, minimum: 0}
  seed: {type: integer, minimum: 0, maximum: 4294967295}  # 32 bits: what numpy and torch both take
  pos_num: {type: number, exclusiveMinimum: 0}
  nonneg_num: {type: number, minimum: 0}
  unit: {type: number, minimum: 0, maximum: 1}
  layout: {type: string, pattern: "^[A-Za-z0-9_./-]+$"}
properties:
  grid_size: {type: integer, minimum: 4, maximum: 128}
  collision_penalty: {$ref: "#/definitions/nonneg_num"}
  goal_reward: {$ref: "#/definitions/pos_num"}
  step_penalty: {$ref: "#/definitions/nonneg_num"}
  max_steps: {$ref: "#/definitions/pos_int"}
  total_steps: {$ref: "#/definitions/pos_int"}
  n_envs: {$ref: "#/definitions/pos_int"}
  gamma: {type: number, exclusiveMinimum: 0, maximum: 1}
  learning_rate: {$ref: "#/definitions/pos_num"}
  batch_size: {$ref: "#/definitions/pos_int"}
  buffer_size: {$ref: "#/definitions/pos_int"}
  learning_starts: {$ref: "#/definitions/nonneg_int"}
  train_frequency: {$ref: "#/definitions/pos_int"}
  target_update_steps: {$ref: "#/definitions/pos_int"}
  n_step: {$ref: "#/definitions/pos_int"}
  double_dqn: {type: boolean}
  epsilon_start: {$ref: "#/definitions/unit"}
  epsilon_end: {$ref: "#/definitions/unit"}
  exploration_fraction: {type: number, exclusiveMinimum: 0, maximum: 1}
  max_grad_norm: {$ref: "#/definitions/pos_num"}
  td_loss: {enum: [squared, huber]}
  device: {enum: [cpu, cuda, auto]}
  checkpoint_every: {$ref: "#/definitions/pos_int"}
  final_eval_tasks: {$ref: "#/definitions/pos_int"}
  eval_every: {$ref: "#/definitions/pos_int"}
  eval_tasks: {$ref: "#/definitions/pos_int"}
  train_map: {$ref: "#/definitions/layout"}
  ars_weight: {$ref: "#/definitions/nonneg_num"}
  ars_learning_rate: {$ref: "#/definitions/pos_num"}
  critic_learning_rate: {$ref: "#/definitions/pos_num"}
  ars_update_every: {$ref: "#/definitions/pos_int"}
  ars_window: {$ref: "#/definitions/pos_int"}
  tau_min: {$ref: "#/definitions/pos_num"}
  ars_reward: {enum: [network, q_features, oracle]}
  ars_reward_init: {enum: [zero, default]}
  ars_after_exploration: {type: boolean}
  per_alpha: {$ref: "#/definitions/unit"}
  per_beta_start: {$ref: "#/definitions/unit"}
  per_eps: {$ref: "#/definitions/pos_num"}
  curriculum_stages: {type: array, minItems: 1, items: {$ref: "#/definitions/layout"}}
  curriculum_eval_every: {$ref: "#/definitions/pos_int"}
  curriculum_eval_tasks: {$ref: "#/definitions/pos_int"}
  curriculum_threshold: {$ref: "#/definitions/unit"}
  curriculum_restart_exploration: {type: boolean}
  iddqn_weight: {$ref: "#/definitions/nonneg_num"}
  count_beta: {$ref: "#/definitions/nonneg_num"}
  eppe_weight: {$ref: "#/definitions/nonneg_num"}
  eppe_adapt_every: {$ref: "#/definitions/pos_int"}
  eppe_adapt_rate: {$ref: "#/definitions/nonneg_num"}
  her_strategy: {enum: [future, episode]}
  her_k: {$ref: "#/definitions/pos_int"}
  her_reward: {enum: [environment, reward_only]}
  her_collisions: {enum: [keep, relabel]}
  seeds: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/definitions/seed"}}
  reference_methods: {type: array, uniqueItems: true, items: {type: string}}
  sensitivity_weights: {type: array, minItems: 1, uniqueItems: true, items: {$ref: "#/definitions/nonneg_num"}}
  eval_layouts: {type: array, minItems: 1, items: {$ref: "#/definitions/layout"}}
  rollout_episodes: {$ref: "#/definitions/pos_int"}
  bootstrap_samples: {$ref: "#/definitions/pos_int"}
  smoothing_window: {$ref: "#/definitions/pos_int"}
  results_dir: {type: string, minLength: 1}
  figures_dir: {type: string, minLength: 1}
required: [grid_size, collision_penalty, goal_reward, step_penalty, max_steps, total_steps, n_envs, gamma,
  learning_rate, batch_size, buffer_size, learning_starts, train_frequency, n_step, double_dqn,
  target_update_steps, epsilon_start, epsilon_end, exploration_fraction, max_grad_norm, td_loss, device, checkpoint_every,
  final_eval_tasks, eval_every, eval_tasks, train_map, ars_weight, ars_learning_rate, critic_learning_rate, ars_update_every,
  ars_window, tau_min, ars_reward, ars_reward_init, ars_after_exploration, per_alpha, per_beta_start, per_eps, curriculum_stages,
  curriculum_eval_every, curriculum_eval_tasks, curriculum_threshold, curriculum_restart_exploration, iddqn_weight, count_beta,
  eppe_weight, eppe_adapt_every, eppe_adapt_rate, her_strategy, her_k, her_reward, her_collisions,
  seeds, reference_methods, sensitivity_weights, eval_layouts,
  rollout_episodes, bootstrap_samples, smoothing_window, results_dir, figures_dir]
