# Thesis Fig. 4.3a: rendezvous, 20 double-integrator agents with global observations (thesis 4.4.2,
# pszoo/RendezvousGlobal-v0), swarm TRPO with parameter sharing, one curve per observation
# representation: NN+ (mean embedding of the extended pair features), NN (mean embedding, basic
# features), RBF and HIST (histogram) summaries read by the flat MLP policy, CONCAT+ (all extended
# pair features concatenated, MLP policy).
# REDUCED for 2 cores: the thesis runs 1e7 env steps per trial with 10 x 2048 steps per iteration
# (163 840 agent transitions of 8 sampled agents per copy); here num_envs 10, horizon 512 (40 960
# agent transitions per iteration) and `budget` env steps per trial; 3 seeds.
# Run: pszoo bench benchmarks/configs/fig4_3a_rendezvous.yaml --workers 2 --no-progress
name: fig4_3a_rendezvous
description: >-
  thesis Fig. 4.3a — rendezvous (20 agents, global observations), swarm TRPO, observation
  representations NN+ / NN / RBF / HIST / CONCAT+. REDUCED budget: 204 800 env steps per trial
  (thesis 1e7), 10 copies x 512 steps per iteration (thesis 10 x 2048), 3 seeds.
seeds: 3
budget: 204800                     # env steps per trial (thesis: 1e7) -- placeholder, to tune
eval: {every: 5, episodes: 10}     # deterministic policy, one episode in each of 10 copies (fixed seeds)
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
    hyper: {policy: nn_mean, num_envs: 10, horizon: 512}
    tasks: [nn_plus, nn]
  trpo_mlp:                        # flat MLP policy (Fig. 4.1b/c, App. A.6.4) on the summaries
    algo: trpo
    hyper: {policy: mlp, num_envs: 10, horizon: 512}
    tasks: [rbf, hist, concat_plus]
