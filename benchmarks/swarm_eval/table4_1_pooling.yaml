# Thesis Table 4.1: how many trials of each pooling found a catching policy on PursuitGlobal-v0
# (10 pursuers, NN+ observations). The trials are the runs of benchmarks/configs/table4_1_pooling.yaml
# (2 per pooling, 245 760 env steps each; thesis 16 trials of 1e7). A trial counts as catching when its
# deterministic policy catches the evader within 1024 steps in at least half of the episodes.
# REDUCED for the shared 2-core machine: 64 episodes per trial.
# Run: pszoo swarm-eval benchmarks/swarm_eval/table4_1_pooling.yaml --out-dir leaderboard/swarm/eval
name: table4_1_pooling
protocol: pooling
description: >-
  thesis Table 4.1 — trials that found a catching policy per pooling (mean / softmax / max).
  REDUCED: 2 trials per pooling of 245 760 env steps (thesis 16 of 1e7), 64 episodes per trial. Our one
  longer NN+ run (swarm_eval_policies pursuit_nn_plus, 409 600 env steps) first caught in its
  deterministic evaluation after 50 iterations (204 800 env steps) and always from 70 (286 720), so at
  this budget a trial catches only if it finds the catching solution early (session 2's 40 960-step
  trials could not).
seed: 0
episodes: 64
batch: 64
catch_threshold: 0.5
policies:
  mean_s0: checkpoint:leaderboard/swarm/checkpoints/pooling_mean_s0.pt
  mean_s1: checkpoint:leaderboard/swarm/checkpoints/pooling_mean_s1.pt
  softmax_s0: checkpoint:leaderboard/swarm/checkpoints/pooling_softmax_s0.pt
  softmax_s1: checkpoint:leaderboard/swarm/checkpoints/pooling_softmax_s1.pt
  max_s0: checkpoint:leaderboard/swarm/checkpoints/pooling_max_s0.pt
  max_s1: checkpoint:leaderboard/swarm/checkpoints/pooling_max_s1.pt
groups:
  mean: [mean_s0, mean_s1]
  softmax: [softmax_s0, softmax_s1]
  max: [max_s0, max_s1]
settings:
  N=10:
    task: pszoo/PursuitGlobal-v0
