# Thesis Fig. 3.4b: the edge task (pszoo/Edge-v0) with history eta = 2 and one curve per observation
# model: sensor (IR readings only), d / b (distance / bearing histogram), 1D (both), 2D (joint
# histogram); swarm TRPO with the history policy (thesis 3.3.3). The thesis: every model forms edges,
# 2D best, 1D comparable.
# REDUCED for 2 cores: 4 copies x 500 steps per iteration, 50 iterations = 100 000 env steps per trial (session 4; the first
# runs had 20 iterations = 40 000, where the returns were still rising; a 200 000-step probe of eta = 2
# kept rising to a sample return of 5 370)
# (the thesis states no budget), 3 seeds (thesis 8).
# Session 4 ran all 3 seeds at this budget (seed 2 last, on the quiet machine, ~100 s per run).
# Run: pszoo bench benchmarks/configs/fig3_4b_edge_obs.yaml --workers 2 --no-progress
name: fig3_4b_edge_obs
description: >-
  thesis Fig. 3.4b — edge task (10 robots, pymunk), eta = 2, observation models sensor / d / b / 1D / 2D,
  swarm TRPO with the history policy. REDUCED budget (2-core machine): 100 000 env steps per trial
  (50 iterations of 4 copies x 500 steps; the thesis states none), 3 seeds (thesis 8).
thesis_ordering: {best: hist_2d, worst: sensor}   # thesis 3.4.1: full distance and bearing best
seeds: 3
budget: 100000
eval: {every: 10, episodes: 4}
tasks:
  sensor:
    id: pszoo/Edge-v0
    kwargs: {obs_model: sensor, history: 2}
  hist_d:
    id: pszoo/Edge-v0
    kwargs: {obs_model: d, history: 2}
  hist_b:
    id: pszoo/Edge-v0
    kwargs: {obs_model: b, history: 2}
  hist_1d:
    id: pszoo/Edge-v0
    kwargs: {obs_model: 1D, history: 2}
  hist_2d:
    id: pszoo/Edge-v0
    kwargs: {obs_model: 2D, history: 2}
algorithms:
  trpo_history:
    algo: trpo
    hyper: {policy: history, num_envs: 4, horizon: 500, sub_agents: null}
