# Policies for the swarm evaluation protocols (thesis 4.4, Figs 4.5, 4.8-4.10; issue 10), trained
# with the project's swarm TRPO (thesis settings except the batch, as in fig4_3a / fig4_6a):
#   rendezvous_local  Fig 4.5 (local): RendezvousLocal-v0, N = 20, NN+ (set, extended), mean embedding
#   pursuit_nn_plus   Figs 4.8/4.9: PursuitGlobal-v0, 10 pursuers, NN+, mean embedding
#   pursuit_local     Fig 4.9 (local): PursuitLocal-v0, 20 pursuers, NN++ (set, comm), mean embedding
#                     (pursuit_local_long: the same at 245 760 env steps)
#   multi_*           Fig 4.10: PursuitMulti-v0, 50 pursuers, 5 evaders: NN+ 2x (two embeddings),
#                     RBF 2x (one RBF summary per set), CONCAT, MOMENTS (flat MLP policy)
# The global rendezvous policy of Fig 4.5 (N = 20) was the fig4_3a_rendezvous NN+ run; rendezvous_global_long
# trains the same NN+ longer (491 520 env steps, run with --seeds 1, the seed of fig4_3a's best NN+ run).
# REDUCED for the shared 2-core machine (about 40 CPU-minutes for this file): 4 copies x 1024 steps
# per iteration (thesis 10 x 2048); per-task budgets below in env steps (thesis 1e7 per trial);
# one seed. The evaluation protocols use the checkpoints these runs leave in <db dir>/checkpoints/;
# the ones used on the leaderboard are copied to leaderboard/swarm/checkpoints/.
# Run: nice -n 5 pszoo bench benchmarks/configs/swarm_eval_policies.yaml --workers 2 --no-progress --db results/swarm_eval.sqlite
name: swarm_eval_policies
description: >-
  policies for the swarm evaluation protocols (issue 10). REDUCED budgets (2-core machine), one seed,
  4 copies x 1024 steps per iteration: pursuit NN+ 409 600 env steps (100 iterations), rendezvous global NN+ 491 520 (120, seed 1), rendezvous local
  81 920 (20) and 163 840 (40), pursuit local 81 920 (20) and 245 760 (60), multi-evader 32 768 (8) per representation;
  thesis 1e7.
seeds: [0]
budget: 81920
eval: {every: 10, episodes: 10}
tasks:
  pursuit_nn_plus:
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: set, feature_set: extended}
    budget: 409600
  rendezvous_global_long:          # the Fig 4.5a/b policy from session 5 (fig4_3a's 147 456-step NN+ settled 0.5 apart)
    id: pszoo/RendezvousGlobal-v0
    kwargs: {obs_model: set, feature_set: extended}
    budget: 491520
  rendezvous_local:                # first try: 20 iterations; it only starts to gather at iteration 16
    id: pszoo/RendezvousLocal-v0
    kwargs: {obs_model: set, feature_set: extended}
  rendezvous_local_long:           # the Fig 4.5 (c, d) policy
    id: pszoo/RendezvousLocal-v0
    kwargs: {obs_model: set, feature_set: extended}
    budget: 163840
  pursuit_local:
    id: pszoo/PursuitLocal-v0
    kwargs: {obs_model: set, feature_set: comm}
  pursuit_local_long:              # the Fig 4.9 policy from session 5 (the 81 920-step one rarely caught)
    id: pszoo/PursuitLocal-v0
    kwargs: {obs_model: set, feature_set: comm}
    budget: 245760
  multi_nn_plus_2x:
    id: pszoo/PursuitMulti-v0
    kwargs: {obs_model: set, feature_set: extended}
    budget: 32768
  multi_rbf_2x:
    id: pszoo/PursuitMulti-v0
    kwargs: {obs_model: rbf, feature_set: basic}
    budget: 32768
  multi_concat:
    id: pszoo/PursuitMulti-v0
    kwargs: {obs_model: concat, feature_set: basic}
    budget: 32768
  multi_moments:
    id: pszoo/PursuitMulti-v0
    kwargs: {obs_model: moments, feature_set: basic}
    budget: 32768
algorithms:
  trpo_nn:
    algo: trpo
    hyper: {policy: nn_mean, num_envs: 4, horizon: 1024}
    tasks: [pursuit_nn_plus, rendezvous_global_long, rendezvous_local, rendezvous_local_long, pursuit_local, pursuit_local_long]
  trpo_nn_2x:
    algo: trpo
    hyper: {policy: nn_mean_2x, num_envs: 4, horizon: 1024}
    tasks: [multi_nn_plus_2x]
  trpo_mlp:
    algo: trpo
    hyper: {policy: mlp, num_envs: 4, horizon: 1024}
    tasks: [multi_rbf_2x, multi_concat, multi_moments]
