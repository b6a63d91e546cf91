# Thesis Fig. 4.5c/d: mean distance between agents over time in local rendezvous
# (RendezvousLocal-v0, d_c = 40, single integrators), the NN+ policy trained with 20 agents
# (rendezvous_local_long of swarm_eval_policies, 163 840 env steps) executed by (c) 20 and (d) 10
# agents, against the consensus + PD controller and random actions, from identical starts.
# The thesis's local policy uses the comm set (NN++); ours uses the extended set (NN+).
# REDUCED for the shared 2-core machine: the first 400 of the 1024 steps, 128 episodes (thesis 1000).
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_5cd_rendezvous_local.yaml --out-dir leaderboard/swarm/eval
name: fig4_5cd_rendezvous_local
protocol: distance
description: >-
  thesis Fig. 4.5c/d — local rendezvous (d_c = 40), NN+ trained with 20 agents, run with 20 and 10,
  vs the consensus + PD controller. REDUCED: 400 steps, 128 episodes (thesis 1000).
seed: 0
episodes: 128
batch: 64
steps: 400
policies:
  nn_plus_local: checkpoint:leaderboard/swarm/checkpoints/rendezvous_local_nn_plus.pt
  consensus: consensus
  random: random
settings:
  (c) local N=20:
    task: pszoo/RendezvousLocal-v0
    kwargs: {n_agents: 20}
  (d) local N=10:
    task: pszoo/RendezvousLocal-v0
    kwargs: {n_agents: 10}
