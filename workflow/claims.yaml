# The paper's claims that CLAIMS.md judges, in its order: for each id, where the paper makes it,
# the claim in a few words, and the paper's sentence(s) verbatim. workflow/scripts/claims.py
# builds each claim's rows (the statistic, the rule that judges it) under the same id.
T2:
  source: §4.1, Table 2
  title: beats the best baseline on the training map
  quote: Table 2 indicates that CLARS-DQN outperforms the baseline models in terms of both task success
    rate and average path length. Compared to the best-performing baseline, CLARS-DQN improves the task
    success rate and average path length by 2% and 7.4%, respectively.
T3:
  source: §4.1, Table 3, abstract
  title: beats the best baseline on the unseen maps
  quote: Specifically, it improves the task success rate and average path length by 12% and 26%, respectively,
    compared to the best-performing baseline.
S4.1-inference:
  source: §4.1
  title: inference time comparable to the baselines
  quote: In addition, experimental results show that the single-step inference time of CLARS-DQN is comparable
    to that of the baseline models.
F2-shaping:
  source: §4.1, Figure 2
  title: every reward-shaping baseline beats DQN
  quote: All reward shaping methods demonstrate performance improvements over vanilla DQN
F2-shaping-efficiency:
  source: §4.1, Figure 2
  title: reward shaping speeds up training over DQN
  quote: This observation suggests that while manually designed reward shaping functions can enhance the
    training efficiency and final performance of DRL models, they may be susceptible to local optima.
F2-DQN-poor:
  source: §4.1, Figure 2
  title: standard DQN performs poorly with sparse rewards
  quote: From the reward curves, it is evident that standard DQN performs poorly in environments with
    sparse rewards.
F2-EPPE:
  source: §4.1, Figure 2
  title: EPPE-DQN is the worst shaping baseline, marginally above DQN
  quote: Among the baselines, EPPE-DQN performs the worst—only marginally better than vanilla DQN.
F2-final:
  source: §4.1, Figure 2, abstract
  title: beats every baseline in final performance
  quote: In contrast, CLARS-DQN significantly outperforms all baselines in both training efficiency and
    final performance
F2-efficiency:
  source: §4.1, Figure 2, abstract, §5
  title: trains more efficiently than every baseline
  quote: In contrast, CLARS-DQN significantly outperforms all baselines in both training efficiency and
    final performance
F2-optimum:
  source: §4.1, Figure 2
  title: converges close to the global optimum
  quote: converging to a solution close to the global optimum.
A-path-quality:
  source: abstract, §5
  title: better path quality than every baseline
  quote: CLARS-DQN outperforms baseline methods in task success rate, path quality, training efficiency,
    and hyperparameter robustness.
T3-magnitude:
  source: §4.1, Table 3, abstract
  title: +12% SR and +26% APL on the unseen maps
  quote: In unseen environments, the method improves task success rate and average path length by 12%
    and 26%, respectively, demonstrating strong generalization.
F3-IDDQN:
  source: §4.1, Figure 3
  title: IDDQN degrades at w = 0.3 and 0.5
  quote: In contrast, the IDDQN model exhibited significantly degraded performance when the reward weight
    was set to 0.3 or 0.5
F3-ARS:
  source: §4.1, Figure 3
  title: ARS-DQN's converged reward is the same at every w
  quote: We observed that for DQN with ARS, although the convergence speeds varied when the weight parameter
    was set to 0.1, 0.3, and 0.5, the maximum cumulative rewards achieved after convergence were similar
    across all three settings.
F3-robust:
  source: §4.1, Figure 3, abstract, §5
  title: ARS-DQN is more robust to w than IDDQN
  quote: indicating that compared to manually designed intrinsic rewards, the adaptive reward exhibits
    stronger robustness to the weight parameter.
S4.1-wR:
  source: §4.1
  title: 'hypothesis: w·R_η stays stable across w'
  quote: This implicit normalization mechanism, consistent with the optimal rewards framework [27], enables
    the learned intrinsic reward to automatically adjust its magnitude inversely to the weight parameter
    w, such that the product w · R η remains approximately stable across different w values.
S4.1-rin:
  source: §4.1
  title: the learned r_in has a different magnitude at each w
  quote: This hypothesis is supported by our observation that learned intrinsic rewards exhibit different
    magnitudes when trained with different w values
T4-time:
  source: §4.2.1, Table 4
  title: ARS-DQN costs about 25% more time per episode than DQN
  quote: ARS-DQN requires 11.04 s per 100 episodes compared to 8.83 s for standard DQN. This represents
    a 25.0% overhead per 100 episodes.
T4-baselines:
  source: §4.2.1, Table 4
  title: ARS-DQN's overhead is above every baseline's
  quote: 'This overhead is higher than other baseline methods (IDDQN: 1.5%, EPPE-DQN: 3.8%, Count-Based
    DQN: 6.5%), which is expected as ARS-DQN introduces additional components for adaptive reward learning.'
T4-overheads:
  source: §4.2.1, Table 4
  title: the baselines cost 1.5%, 3.8% and 6.5% more than DQN
  quote: 'This overhead is higher than other baseline methods (IDDQN: 1.5%, EPPE-DQN: 3.8%, Count-Based
    DQN: 6.5%)'
T4-offset:
  source: §4.2.1
  title: ARS-DQN's faster convergence offsets its per-episode overhead
  quote: Although the per-episode overhead is 25.0%, ARS-DQN achieves faster convergence (see Section
    4.1), potentially requiring fewer total episodes to reach the target performance, which may offset
    the per-episode overhead.
T5-split:
  source: §4.2.1, Table 5
  title: 'ARS-DQN''s time: 18.0% ARS, 4.9% DQN, 77.1% other'
  quote: Table 5 shows that the ARS-specific components account for 1.99 s (18.0% of total time) per 100
    episodes, while the DQN base components account for 0.54 s (4.9% of total time). The majority of training
    time (77.1%, 8.51 s) is spent on other operations such as environment interaction, experience replay
    sampling, and data processing.
T5-absolute:
  source: §4.2.1, §4.2.3
  title: the 2.21 s absolute overhead is minimal
  quote: The absolute additional time per 100 episodes (2.21 s) is minimal in practice.
T6-memory:
  source: §4.2.2, Table 6
  title: ARS-DQN doubles the parameter memory
  quote: ARS-DQN requires 38.43 MB for network parameters compared to 19.22 MB for standard DQN, representing
    a 100.0% overhead (doubling the parameter memory). The additional 19.21 MB is used for the intrinsic
    reward network (9.61 MB) and critic network (9.60 MB).
T6-share:
  source: §4.2.3
  title: the extra parameters are only 4% of total memory
  quote: 'The efficiency trade-off is favorable: a 25.0% per-episode time overhead and 100.0% parameter
    memory overhead (but only 4% of total memory) result in substantial performance improvements.'
F4a-ARS-most:
  source: §4.3, Figure 4a, Table 7
  title: ARS matters most for final performance
  quote: As illustrated in Figure 4a, the ARS module has the most significant impact on the model’s final
    performance. … Among them, ARS plays a decisive role in improving the model’s final performance.
F4a-ARS-efficiency:
  source: §4.3, Figure 4a
  title: ARS improves training efficiency
  quote: With the ARS module, training efficiency is greatly improved
F4a-ARS-final:
  source: §4.3, Figure 4a
  title: with ARS the converged reward is higher
  quote: and the cumulative reward obtained after convergence is notably higher than that of the model
    without ARS.
F4b-PER-final:
  source: §4.3, Figure 4b
  title: PER barely changes final performance
  quote: Comparing the reward curves in Figure 4b, we observe that the inclusion of the PER module has
    minimal effect on the model’s final performance after convergence.
F4b-PER-stages:
  source: §4.3, Figure 4b
  title: PER speeds up every curriculum stage
  quote: However, at each stage of curriculum learning, models with the PER module achieve faster cumulative
    reward growth, indicating that PER positively contributes to training efficiency by prioritizing the
    selection of more informative samples and enabling the model to optimize its policy more rapidly.
F4c-CL:
  source: §4.3, Figure 4c
  title: CL improves training efficiency and final performance
  quote: As shown in Figure 4c, models that include the CL module exhibit improvements in both training
    efficiency and performance. The reward curves converge more quickly, and the final cumulative rewards
    are higher compared to models without CL.
T7-generalization:
  source: §4.3, Table 7
  title: ARS and CL both improve generalization
  quote: The results indicate that both ARS and CL significantly enhance the model’s generalization performance.
T7-PER:
  source: §4.3, Table 7
  title: PER helps generalization modestly
  quote: During training, the PER module improves training efficiency and contributes modestly to enhancing
    generalization capability.
A-PER:
  source: abstract, §3.2
  title: PER improves sample efficiency and stability
  quote: Training also incorporates Prioritized Experience Replay (PER) to improve sample efficiency and
    training stability.
# The method's own claims, which no run here can test: what would be measured, and why it is not.
M-softmax:
  source: §3.1, Appendix A
  title: the softmax approximation's gradient error is O(ε)
  quote: When using ϵ-greedy action selection with exploration rate ϵ > 0, the softmax policy approximation
    provides an effective gradient estimate for meta-gradient computation.
  statistic: ‖g_true − ĝ_softmax‖ against ε on run data
  not_tested: 'not measured: it needs the gradient of (13) under both policies on stored states at several
    ε; the runs keep neither the gradients nor Q on their states'
M-off-policy:
  source: §1, §3.2
  title: PER makes ARS more stable than on-policy ExploRS
  quote: The original method in [18], however, is on-policy and suffers from low sample efficiency and
    instability due to correlated samples.
  statistic: stability of ARS with PER against an on-policy ARS
  not_tested: 'no on-policy configuration: the pipeline trains no ExploRS-style agent (and our (13) itself
    samples recent, on-policy transitions, learning.md)'
M-coupling:
  source: abstract, §1, §4.1
  title: ARS reduces reward coupling and expert knowledge
  quote: ARS-DQN, which augments the DQN framework with a learnable intrinsic reward function to reduce
    reward sparsity and dependence on expert knowledge
  statistic: reward coupling; dependence on expert knowledge
  not_tested: 'not a measurable quantity as stated: the paper defines neither; its testable consequence,
    robustness to w, is F3-robust'
