# Thesis Figs. 4.8 / 4.9: probability that the evader is caught by step t (PursuitGlobal-v0, one
# evader twice as fast as the pursuers, torus), policies trained with 10 pursuers executed with 5,
# 10, 20 and 50, against the Voronoi-partition pursuit of Zhou et al. (algos.baselines.VoronoiPursuit)
# and random actions. The local task (Fig. 4.9) is in fig4_9_capture_local.yaml.
# Policies: pursuit_nn_plus of swarm_eval_policies (NN+, 409 600 env steps), the best NN+ and RBF
# trials of fig4_6a_pursuit (163 840 env steps).
# REDUCED for the shared 2-core machine: 96 episodes per curve (thesis 1000), full 1024-step episodes.
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_8_capture.yaml --out-dir leaderboard/swarm/eval
name: fig4_8_capture
protocol: capture
description: >-
  thesis Fig. 4.8 — capture probability, pursuit policies trained with 10 pursuers, run with 5 to 50,
  vs the Voronoi strategy. REDUCED: 96 episodes per curve (thesis 1000), 1024 steps.
seed: 0
episodes: 96
batch: 96
policies:
  nn_plus: checkpoint:leaderboard/swarm/checkpoints/pursuit_global_nn_plus.pt
  nn_plus_163k: checkpoint:leaderboard/swarm/checkpoints/pursuit_global_nn_plus_fig4_6a.pt
  rbf_163k: checkpoint:leaderboard/swarm/checkpoints/pursuit_global_rbf.pt
  voronoi: voronoi
  random: random
settings:
  (a) N=5:
    task: pszoo/PursuitGlobal-v0
    kwargs: {n_agents: 5}
    policies: [nn_plus, rbf_163k, voronoi]
  (b) N=10:
    task: pszoo/PursuitGlobal-v0
    kwargs: {n_agents: 10}
    policies: [nn_plus, nn_plus_163k, rbf_163k, voronoi, random]
  (c) N=20:
    task: pszoo/PursuitGlobal-v0
    kwargs: {n_agents: 20}
    policies: [nn_plus, rbf_163k, voronoi]
  (d) N=50:
    task: pszoo/PursuitGlobal-v0
    kwargs: {n_agents: 50}
    policies: [nn_plus, rbf_163k, voronoi]
