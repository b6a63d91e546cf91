# Thesis Fig. 3.4a: the edge task (pszoo/Edge-v0, 10 Colias-like robots on pymunk, Eq. 3.1) with the
# 2-D distance x bearing histogram, one curve per history length eta = 2, 4, 8; swarm TRPO with the
# history policy (algos.policies.history: each (a_{k-1}, o_k) through shared 128 and 16 ReLU units,
# concatenated, then the two motor actions; thesis 3.3.3). The thesis finds no gain from longer
# histories (eta = 2 suffices).
# REDUCED for 2 cores: the thesis states no budget (its curves average 8 trials); here 4 copies x 500
# steps (one 500-step episode per copy) per iteration, 50 iterations = 100 000 env steps per trial (session 4; the first
# runs had 20 iterations = 40 000, where the returns were still rising; a 200 000-step probe of eta = 2
# kept rising to a sample return of 5 370),
# 3 seeds. The other TRPO settings are the project's defaults (the thesis author's chapter-4 ones).
# Run: pszoo bench benchmarks/configs/fig3_4a_edge_history.yaml --workers 2 --no-progress
name: fig3_4a_edge_history
description: >-
  thesis Fig. 3.4a — edge task (10 robots, pymunk), 2-D histogram, history eta = 2 / 4 / 8, swarm TRPO
  with the history policy. REDUCED budget (2-core machine): 100 000 env steps per trial (50 iterations of
  4 copies x 500 steps; the thesis states none), 3 seeds (thesis 8).
seeds: 3
budget: 100000                      # env steps per trial
eval: {every: 10, episodes: 4}     # deterministic policy, one episode in each of 4 copies (fixed seeds)
tasks:
  eta2:
    id: pszoo/Edge-v0
    kwargs: {obs_model: 2D, history: 2}
  eta4:
    id: pszoo/Edge-v0
    kwargs: {obs_model: 2D, history: 4}
  eta8:
    id: pszoo/Edge-v0
    kwargs: {obs_model: 2D, history: 8}
algorithms:
  trpo_history:
    algo: trpo
    hyper: {policy: history, num_envs: 4, horizon: 500, sub_agents: null}
