# Thesis Fig. 4.5b: the global rendezvous policies trained with 20 agents, executed by 100 agents,
# against the consensus + PD controller (a separate file because it runs fewer episodes); policies as in
# fig4_5_rendezvous.yaml (nn_plus_491k: the NN+ trained to 491 520 env steps).
# REDUCED for the shared 2-core machine: 48 episodes (thesis 1000), the first 400 of 1024 steps.
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_5b_rendezvous_n100.yaml --out-dir leaderboard/swarm/eval
name: fig4_5b_rendezvous_n100
protocol: distance
description: >-
  thesis Fig. 4.5b — global rendezvous policies trained with 20 agents, run with 100.
  REDUCED: 400 steps, 48 episodes (thesis 1000).
seed: 0
episodes: 48
batch: 48
steps: 400
policies:
  nn_plus: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn_plus.pt
  nn_plus_491k: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn_plus_491k.pt
  nn: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn.pt
  rbf: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_rbf.pt
  consensus: consensus
settings:
  (b) global N=100:
    task: pszoo/RendezvousGlobal-v0
    kwargs: {n_agents: 100}
