# CLARS reproduction: every hyperparameter, with where its value comes from.
#   paper: stated in the paper (section given)   ref: from the cited work it follows (named)
#   ours:  the paper is silent (its Table 1 is not in our text); why we chose the value
# `clars train --set key=value` overrides any key of the training part, and `--config FILE` the
# keys FILE names (the pipeline writes each run's as results/runs/<run>/config.yaml); the schema
# is workflow/schemas/config.schema.yaml.

# ---- environment (section 2) ----
grid_size: 16              # ours: the layouts' side; the smallest at which all eight stay recognizable (see paper_figures/layouts.png); one update costs ~0.7x a 20x20 one
collision_penalty: 1.0     # ours: λ1; the same magnitude as the goal reward, so crashing is as bad as reaching is good
goal_reward: 1.0           # ours: λ2
step_penalty: 0.01         # ours: λ3; a 100-step walk costs as much as one collision
max_steps: 80              # ours: 5 × grid_size; longer than any optimal path in the eight layouts

# ---- shared by every method (section 4: "the same network architecture and hyperparameters") ----
total_steps: 600000        # ours: environment steps per run (episodes vary: a collision ends one). The budget rule (learning.md items 17-18): the smallest multiple of 100000 at which CLARS-DQN with this learner flattens in a 2-seed probe, never above 600000; it was still learning at 400000 (+0.065 [+0.030, +0.101]) and at 500000 (+0.052 [+0.026, +0.078]), so the cap
n_envs: 16                 # ours: copies of the map stepped together; acting is one forward pass for all of them
gamma: 0.95                # ours: at 0.99 the action gaps (≈1−γ²) drown in approximation error: on a 5×5 room greedy SR 0.14-0.25 vs 0.98-1.00 at γ=0.95 (learning.md item 11)
learning_rate: 0.0005      # ours: Adam step size of the Q-network, fast enough for the short default budget
batch_size: 64             # ref: CleanRL dqn.py uses 128; ours 64: a 128 batch cost 1.65x per update for no faster learning per update (learning.md)
buffer_size: 50000         # ours: the last quarter of a run
# The clock is the environment step (clars/training/learner.py says why); Algorithm 1's N_π and N_Q become
# one gradient step per train_frequency environment steps (results/benchmarks/learning.md).
learning_starts: 1000      # ours: environment steps before the first gradient step
train_frequency: 4         # ours: environment steps per gradient step (N_π, N_Q of Algorithm 1 as a replay ratio); 4 reached greedy SR 0.9 in fewer updates than 2, and updates are what costs (learning.md item 4)
target_update_steps: 100   # ours: gradient steps between hard target copies; CleanRL's 500 are env steps at train_frequency 10, i.e. 50 gradient steps
n_step: 1                  # ours: 1-step targets; 3-step targets learned worse (results/benchmarks/learning.md)
double_dqn: false          # ours: Double DQN's target (van Hasselt et al. 2016) is an option, off: not measured to help (learning.md)
epsilon_start: 1.0         # ref: CleanRL dqn.py
epsilon_end: 0.05          # ref: CleanRL dqn.py
exploration_fraction: 0.2  # ref: CleanRL's exploration_fraction (0.5 in dqn.py, 0.1 in dqn_atari.py); ours 0.2: ε reaches 0.05 at 40000 steps
max_grad_norm: 10.0        # ours: gradient clipping keeps early updates on ±1 rewards stable
td_loss: squared           # paper eq. (15): the squared TD error. ref: SB3's DQN takes huber (smooth L1, δ = 1), the learning study's peer-gap candidate (learning.md)
device: cpu                # ours: cpu, cuda or auto; `clars train --device` sets it (the paper profile sets auto)
checkpoint_every: 20000    # ours: environment steps between resumable checkpoints (a killed job loses ~2 minutes)
final_eval_tasks: 300      # ours: the fixed training-map task set size at the end of a run (maps/<map>.tasks.csv)
eval_every: 4000           # ours: environment steps between greedy evaluations on the training map, for the learning curves
eval_tasks: 100            # ours: the first 100 of the training map's fixed tasks (~0.3 s an evaluation, not counted as training time)
train_map: fishbone        # paper section 4: the baselines (and the last curriculum stage) train on fishbone

# The ARS, PER, curriculum, baselines and HER sections hold keys that one method reads (clars/algos/__init__.py
# OWN_KEYS): changing one makes only that method's runs stale.

# ---- ARS, adaptive reward shaping (sections 3.1, 3.2; ExploRS, Devidze et al. 2022) ----
ars_weight: 0.1            # paper section 4.1: w ∈ {0.1, 0.3, 0.5} studied; ours: 0.1 as the default
ars_learning_rate: 0.0001  # ours: α_η for q_features, the r below (learning.md item 15). With the paper's r_η network (ars_reward: network) use 1e-5: at 1e-4, (13) drove that network to ±1 per action in every state on 2 of 3 seeds, which then ended at 0.85 and 0.52 greedy success on blank against ≥ 0.96 for PER alone (learning.md item 10)
critic_learning_rate: 0.0005  # ours: same as the Q-network
ars_update_every: 8        # ours: N_r as Q gradient steps per η (and critic) step; section 3.4 updates η less often than Q
ars_window: 4096           # ref: ExploRS updates η on recent on-policy data; ours: (13) and (16) sample the last 4096 stored transitions
tau_min: 0.05              # ours: floor of the softmax temperature τ = ε (section 3.1), ε's own final value
ars_reward: q_features     # ours: r_η as a linear head on the Q-network's features, the only r_η of the learning study that learned a reward of the state (r's best move a shortest-path move in 82-86% of states against 49% for the best fixed move) and learned blank as PER alone did (0.961 vs 0.970) (learning.md item 15). paper section 3.1: r_η is a network of its own (network)
ars_reward_init: zero      # ours: r_η's output layer (ars_reward: network) starts at zero, so ARS starts as no shaping. ref: ExploRS's reward network starts at PyTorch's default initialisation (default), a candidate of the learning study (learning.md item 13)
ars_after_exploration: true  # ours: the shaping and (13) start once ε first reaches its floor, as ExploRS switches its learned reward on late (learning.md item 15)

# ---- PER, prioritized replay (section 3.2; Schaul et al. 2016) ----
per_alpha: 0.6             # ref: Schaul et al. 2016, proportional variant
per_beta_start: 0.4        # ref: Schaul et al. 2016, annealed linearly to 1 over training
per_eps: 0.00001           # ref: Schaul et al. 2016 "small positive constant"

# ---- curriculum (section 3.3) ----
curriculum_stages: [blank, rectangular, fishbone]  # paper section 4
curriculum_eval_every: 2000  # ours: N_e of Algorithm 1 in environment steps (not episodes), between stage evaluations
curriculum_eval_tasks: 100  # paper Algorithm 1: 100 random test cases
curriculum_threshold: 0.8   # paper section 3.3: 80% success
curriculum_restart_exploration: false  # ours: ε keeps its one schedule across stage changes: restarting it on each new map entered fishbone later and learned it no faster (first SR 0.8 142000 / 180000 steps after entering vs 158000 / 156000; learning.md item 16)

# ---- baselines ----
iddqn_weight: 0.1          # paper section 4.1: w ∈ {0.1, 0.3, 0.5}; ours: 0.1 default, as for ARS
count_beta: 0.01           # ours: β of β/√N(s) equal to λ3: a larger bonus pays the agent for wandering (a first visit would out-earn the step penalty)
eppe_weight: 0.1           # ours: total weight of EPPE's reward components, the same scale as w
eppe_adapt_every: 50       # ours: episodes between EPPE weight and learning-rate adaptations
eppe_adapt_rate: 0.5       # ours: step size of the multiplicative weight update

# ---- HER, hindsight experience replay (her_dqn: a reference method, not in the paper; Andrychowicz et al. 2017) ----
her_strategy: future       # ref: Andrychowicz et al. 2017 (section 4.5): a relabelled goal is a cell the agent reached later in the same episode, their best strategy; episode draws from the whole episode
her_k: 4                   # ref: Andrychowicz et al. 2017: k = 4 relabelled goals per stored transition; at the same buffer_size the replay then spans about a fifth of DQN's environment steps
her_reward: environment    # ours: a relabelled step's reward and end are clars.envs.gridpath._transition's for the new goal, reaching it ends the episode as in the task; reward_only keeps the real episode's end (SB3's HerReplayBuffer) and would bootstrap from the agent standing on its goal, a state the task never has
her_collisions: keep       # ours: a collision is stored once, with its real goal: "future" offers it no goal but the cell it stayed in, and its −λ1 and end are the same for every goal; relabel gives it k goals from the cells the episode reached before

# ---- pipeline (workflow/rules) ----
seeds: [0, 1, 2, 3, 4]                 # ours: the decisive run (wave 1 seeds 0-2, wave 2 seeds 3-4); five, so a t interval's quantile is 2.78, not 4.30 (README explains)
reference_methods: [her_dqn]          # ours: methods the paper lacks (clars.algos.REFERENCE_METHODS), trained as every configuration and shown beside the paper's methods in Tables 2-3, Figure 2 and fig_greedy_success, never judged in CLAIMS.md
sensitivity_weights: [0.1, 0.3, 0.5]   # paper section 4.1
eval_layouts: [fishbone, chevron, discrete_cross_aisle, diagonal_cross_aisle, flying_v, leaf]
rollout_episodes: 3                    # ours: episodes per rerun recording
bootstrap_samples: 2000                # ours: unused since CLAIMS.md's intervals became t intervals (analysis.py); kept while the pinned runs' summary.json, whose config records it, are checked by verify.py
smoothing_window: 100                  # ours: episodes in the moving average of the reward curves
results_dir: results
figures_dir: paper_figures
