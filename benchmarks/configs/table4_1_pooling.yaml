# Thesis Table 4.1: how often swarm TRPO finds a catching policy on PursuitGlobal-v0 (10 pursuers,
# NN+ observations) with mean, softmax (alpha = 1) and max pooling of the neighbour embedding.
# The thesis counts catching policies among 16 trials per pooling; `pszoo swarm-eval
# benchmarks/swarm_eval/table4_1_pooling.yaml` evaluates the checkpoints of these runs (a trial "found a
# catching policy" when its deterministic policy catches the evader in at least half of the
# protocol's episodes).
# REDUCED for the shared 2-core machine: 12 trials per pooling (thesis 16; 2 in session 4, 10 more in session 5), 245 760 env steps each
# (60 iterations of 4 copies x 1024 steps; thesis 1e7), about 3-5 CPU-minutes per trial on an idle
# machine. (Session 2 ran 40 960 steps, where no trial could catch: the one longer NN+ run first
# caught after 204 800 env steps.)
# Run: nice -n 5 pszoo bench benchmarks/configs/table4_1_pooling.yaml --workers 2 --no-progress --db results/table4_1_245k.sqlite
name: table4_1_pooling
description: >-
  thesis Table 4.1 — pooling of the mean embedding (mean / softmax / max) on pursuit (10 pursuers, NN+).
  REDUCED: 12 trials per pooling (thesis 16), 245 760 env steps per trial (thesis 1e7), 4 copies x 1024 steps.
seeds: 12
budget: 245760
eval: {every: 10, episodes: 10}
tasks:
  pursuit:
    id: pszoo/PursuitGlobal-v0
    kwargs: {obs_model: set, feature_set: extended}
algorithms:
  mean:
    algo: trpo
    hyper: {policy: nn_mean, num_envs: 4, horizon: 1024}
  softmax:
    algo: trpo
    hyper: {policy: nn_softmax, num_envs: 4, horizon: 1024}
  max:
    algo: trpo
    hyper: {policy: nn_max, num_envs: 4, horizon: 1024}
