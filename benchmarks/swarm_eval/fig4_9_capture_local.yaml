# Thesis Fig. 4.9: probability that the evader is caught by step t with local observations
# (PursuitLocal-v0: 20 pursuers, comm radius d_c = 40, evader observed within d_o = 20), the NN++
# policy (comm set: shortest-path features; pursuit_local of swarm_eval_policies, 81 920 env steps)
# against the Voronoi pursuit of Zhou et al. (given global information: it assumes the evader is
# always visible) and random actions, from identical starts.
# REDUCED for the shared 2-core machine: 128 episodes per curve (thesis 1000), full 1024-step episodes.
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_9_capture_local.yaml --out-dir leaderboard/swarm/eval
name: fig4_9_capture_local
protocol: capture
description: >-
  thesis Fig. 4.9 — capture probability with local observations (20 pursuers), NN++ vs the Voronoi
  strategy. REDUCED: 128 episodes (thesis 1000), 1024 steps.
seed: 0
episodes: 128
batch: 64
policies:
  nn_plus_plus: checkpoint:leaderboard/swarm/checkpoints/pursuit_local_nn_plus_plus.pt
  voronoi: voronoi
  random: random
settings:
  (e) local N=20:
    task: pszoo/PursuitLocal-v0
    kwargs: {n_agents: 20}
