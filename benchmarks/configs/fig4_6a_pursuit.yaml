# Thesis Fig. 4.6a: pursuit of one evader by 10 pursuers on a torus with global observations
# (thesis 4.4.3, pszoo/PursuitGlobal-v0), swarm TRPO with parameter sharing, one curve per
# observation representation: NN+ (mean embedding of the extended pair features), RBF and HIST
# (histogram) summaries and CONCAT+ (extended pair features concatenated), the last three read by the
# flat MLP policy. An episode ends at capture; the deterministic evaluation reports the capture rate.
# REDUCED for 2 cores: the thesis runs 1e7 env steps per trial with 10 x 2048 steps per iteration
# (163 840 agent transitions of 8 sampled agents per copy); here 4 copies x 1024 steps per iteration
# (32 768 agent transitions, one whole episode per copy) and 40 iterations = 163 840 env steps per
# trial (1.6 % of the thesis's budget); 3 seeds. The other TRPO settings are the thesis's.
# Run: pszoo bench benchmarks/configs/fig4_6a_pursuit.yaml --workers 2 --no-progress
name: fig4_6a_pursuit
description: >-
  thesis Fig. 4.6a — pursuit (10 pursuers, 1 evader, global observations), swarm TRPO, observation
  representations NN+ / RBF / HIST / CONCAT+. REDUCED budget (2-core machine): 163 840 env steps per trial
  (40 iterations; thesis 1e7, about 490 iterations), 4 copies x 1024 steps per iteration (thesis
  10 x 2048), 3 seeds.
thesis_ordering: {best: nn_plus, worst: hist}   # thesis 4.4.2/4.4.3: NN+ best, histogram worst
seeds: 3
budget: 163840                     # env steps per trial (thesis: 1e7)
eval: {every: 10, episodes: 10}     # deterministic policy, one episode in each of 10 copies (fixed seeds)
tasks:
  nn_plus:
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: set, feature_set: extended}
  rbf:
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: rbf, feature_set: basic}
  hist:
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: hist2d}
  concat_plus:                     # the thesis's Fig. 4.6 legend: CONCAT+ (extended set)
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: concat, feature_set: extended}
algorithms:
  trpo_nn:                         # mean-embedding policy (thesis Fig. 4.1a) on the set observations
    algo: trpo
    hyper: {policy: nn_mean, num_envs: 4, horizon: 1024}
    tasks: [nn_plus]
  trpo_mlp:                        # flat MLP policy (Fig. 4.1b/c, App. A.6.4) on the summaries
    algo: trpo
    hyper: {policy: mlp, num_envs: 4, horizon: 1024}
    tasks: [rbf, hist, concat_plus]
