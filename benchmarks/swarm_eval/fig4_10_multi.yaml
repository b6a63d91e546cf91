# Thesis Fig. 4.10: evaders caught per episode in PursuitMulti-v0 (50 pursuers, 5 respawning
# evaders, capture radius 3) for NN+ 2x (two mean embeddings), RBF 2x, CONCAT and MOMENTS policies
# (swarm_eval_policies, 32 768 env steps each — far below the thesis's 1e7) and random actions.
# The thesis plots learning curves; this protocol evaluates the final deterministic policies.
# REDUCED for the shared 2-core machine: 32 episodes per policy (of 1024 steps).
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_10_multi.yaml --out-dir leaderboard/swarm/eval
name: fig4_10_multi
protocol: multi
description: >-
  thesis Fig. 4.10 — evaders caught per 1024-step episode with 50 pursuers and 5 evaders.
  REDUCED: policies trained for 32 768 env steps (thesis 1e7), 32 episodes each.
seed: 0
episodes: 32
batch: 32
policies:
  nn_plus_2x: checkpoint:leaderboard/swarm/checkpoints/multi_nn_plus_2x.pt
  rbf_2x: checkpoint:leaderboard/swarm/checkpoints/multi_rbf_2x.pt
  concat: checkpoint:leaderboard/swarm/checkpoints/multi_concat.pt
  moments: checkpoint:leaderboard/swarm/checkpoints/multi_moments.pt
  random: random
settings:
  N=50:
    task: pszoo/PursuitMulti-v0
