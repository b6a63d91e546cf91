# Thesis Fig. 4.3a: rendezvous, 20 double-integrator agents with global observations (thesis 4.4.2,
# pszoo/RendezvousGlobal-v0), swarm TRPO with parameter sharing, one curve per observation
# representation: NN+ (mean embedding of the extended pair features), NN (mean embedding, basic
# features), RBF and HIST (histogram) summaries read by the flat MLP policy, CONCAT+ (all extended
# pair features concatenated, MLP policy).
# REDUCED for 2 cores: the thesis runs 1e7 env steps per trial with 10 x 2048 steps per iteration
# (163 840 agent transitions of 8 sampled agents per copy); here 4 copies x 1024 steps per iteration
# (32 768 agent transitions, one whole episode per copy) and 36 iterations = 147 456 env steps per
# trial (1.5 % of the thesis's budget); 3 seeds. The other TRPO settings are the thesis's.
# Run: pszoo bench benchmarks/configs/fig4_3a_rendezvous.yaml --workers 2 --no-progress
name: fig4_3a_rendezvous
description: >-
  thesis Fig. 4.3a — rendezvous (20 agents, global observations), swarm TRPO, observation
  representations NN+ / NN / RBF / HIST / CONCAT+. REDUCED budget (2-core machine): 147 456 env steps per trial
  (36 iterations; thesis 1e7, about 490 iterations), 4 copies x 1024 steps per iteration (thesis
  10 x 2048), 3 seeds.
thesis_ordering: {best: nn_plus, worst: hist}   # thesis 4.4.2/4.4.3: NN+ best, histogram worst
seeds: 3
budget: 147456                     # env steps per trial (thesis: 1e7)
eval: {every: 10, episodes: 10}     # deterministic policy, one episode in each of 10 copies (fixed seeds)
tasks:
  nn_plus:
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: set, feature_set: extended}
  nn:
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: set, feature_set: basic}
  rbf:
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: rbf, feature_set: basic}
  hist:
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: hist2d}
  concat_plus:
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: concat, feature_set: extended}
algorithms:
  trpo_nn:                         # mean-embedding policy (thesis Fig. 4.1a) on the set observations
    algo: trpo
    hyper: {policy: nn_mean, num_envs: 4, horizon: 1024}
    tasks: [nn_plus, nn]
  trpo_mlp:                        # flat MLP policy (Fig. 4.1b/c, App. A.6.4) on the summaries
    algo: trpo
    hyper: {policy: mlp, num_envs: 4, horizon: 1024}
    tasks: [rbf, hist, concat_plus]
