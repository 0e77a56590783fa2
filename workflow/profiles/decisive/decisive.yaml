# Overrides of workflow/config.yaml for the decisive pinned run: the values workflow/config.yaml
# takes when a wave of it lands in results/ (each justified there).
total_steps: 600000        # the budget rule (learning.md items 17-18): the smallest multiple of 100000 at which CLARS-DQN with this learner flattens in a 2-seed probe, never above 600000; still learning at 400000 (+0.065 [+0.030, +0.101]) and at 500000 (+0.052 [+0.026, +0.078]), so the cap
seeds: [0, 1, 2]           # wave 1 (wave 2: --config 'seeds=[3,4]'); 5 seeds in all
ars_reward: q_features     # learning.md item 15: the only r that learned a reward of the state
ars_after_exploration: true
ars_learning_rate: 0.0001
reference_methods: [her_dqn]
results_dir: staging
figures_dir: staging/figures
