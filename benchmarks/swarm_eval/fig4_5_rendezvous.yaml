# Thesis Fig. 4.5: mean distance between agents over time in rendezvous, the best learned policies
# (trained with 20 agents) against the consensus protocol with the PD conversion (App. A.4), from
# identical starts: (a) global N = 20 here; (b) global N = 100 in fig4_5b_rendezvous_n100.yaml,
# (c) local N = 20 and (d) local N = 10 in fig4_5cd_rendezvous_local.yaml.
# Policies: the best seed (deterministic return) of each representation of fig4_3a_rendezvous
# (NN+, NN, RBF; 147 456 env steps each) and nn_plus_491k, the same NN+ trained to 491 520 env steps
# (swarm_eval_policies rendezvous_global_long, seed 1); checkpoints in leaderboard/swarm/checkpoints/ (see its README).
# REDUCED for the shared 2-core machine: the first 400 of the 1024 steps (the curves are flat
# after ~200 steps, thesis 4.4.2); the thesis's 1000 episodes (512 before session 5).
# Run: pszoo swarm-eval benchmarks/swarm_eval/fig4_5_rendezvous.yaml --out-dir leaderboard/swarm/eval
name: fig4_5_rendezvous
protocol: distance
description: >-
  thesis Fig. 4.5a — mean inter-agent distance, global rendezvous policies trained and run with 20 agents
  vs the consensus + PD controller. REDUCED: 400 of 1024 steps; 1000 episodes as in the thesis.
seed: 0
episodes: 1000
batch: 64
steps: 400
policies:
  nn_plus: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn_plus.pt
  nn_plus_491k: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn_plus_491k.pt
  nn: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_nn.pt
  rbf: checkpoint:leaderboard/swarm/checkpoints/rendezvous_global_rbf.pt
  consensus: consensus
  random: random
settings:
  (a) global N=20:
    task: pszoo/RendezvousGlobal-v0
    kwargs: {n_agents: 20}
