# Thesis Fig. 4.9: probability that the evader is caught by step t with local observations
# (PursuitLocal-v0: 20 pursuers, comm radius d_c = 40, evader observed within d_o = 20), the NN++
# policy (comm set: shortest-path features; pursuit_local_long of swarm_eval_policies, 245 760 env steps,
# beside the first 81 920-step pursuit_local run)
# against the Voronoi pursuit of Zhou et al. (given global information: it assumes the evader is
# always visible) and random actions, from identical starts.
# REDUCED for the shared 2-core machine: the policies' training budgets; the thesis's 1000 episodes per curve (128 before session 5), full 1024-step episodes.
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_9_capture_local.yaml --out-dir leaderboard/swarm/eval
name: fig4_9_capture_local
protocol: capture
description: >-
  thesis Fig. 4.9 — capture probability with local observations (20 pursuers), NN++ vs the Voronoi
  strategy. REDUCED: NN++ trained for 245 760 env steps (and 81 920: nn_plus_plus_82k; thesis 1e7); 1000 episodes as in the thesis, 1024 steps.
seed: 0
episodes: 1000
batch: 64
policies:
  nn_plus_plus: checkpoint:leaderboard/swarm/checkpoints/pursuit_local_nn_plus_plus_245k.pt
  nn_plus_plus_82k: checkpoint:leaderboard/swarm/checkpoints/pursuit_local_nn_plus_plus.pt
  voronoi: voronoi
  random: random
settings:
  (e) local N=20:
    task: pszoo/PursuitLocal-v0
    kwargs: {n_agents: 20}
