# Thesis Fig. 3.4c: the link task (pszoo/Link-v0, 10 robots connect two points >= 0.75 m apart,
# reward d_opt / d_sp) with history eta = 2 and one curve per observation model: sensor, 1D, 2D and
# 2DSP (2-D shortest-path partitions, the communication protocol of 3.2); swarm TRPO with the history
# policy. The thesis: 2DSP best, 1D above 2D, models without shortest paths struggle.
# The link task's d_c is 0.24 m (swarm_envs/tasks/link.py LINK_RANGE): at 0.2 m (the first runs) a
# random swarm links in 0.0125 % of the steps; the 40 000-step trials stayed at 0 and a 200 000-step
# 2DSP probe at a sample return of 0-8.
# REDUCED for 2 cores: 4 copies x 500 steps per iteration, 50 iterations = 100 000 env steps per trial
# (the thesis states no budget), 3 seeds (thesis 8).
# Run: pszoo bench benchmarks/configs/fig3_4c_link.yaml --workers 2 --no-progress
name: fig3_4c_link
description: >-
  thesis Fig. 3.4c — link task (10 robots, pymunk), eta = 2, observation models sensor / 1D / 2D / 2DSP,
  swarm TRPO with the history policy. REDUCED budget (2-core machine): 100 000 env steps per trial
  (50 iterations of 4 copies x 500 steps, d_c = 0.24 m; the thesis states none), 3 seeds (thesis 8).
thesis_ordering: {best: sp_2d, worst: sensor}   # thesis 3.4.2: 2DSP best
seeds: 3
budget: 100000
eval: {every: 10, episodes: 4}
tasks:
  sensor:
    id: pszoo/Link-v0
    kwargs: {obs_model: sensor, history: 2}
  hist_1d:
    id: pszoo/Link-v0
    kwargs: {obs_model: 1D, history: 2}
  hist_2d:
    id: pszoo/Link-v0
    kwargs: {obs_model: 2D, history: 2}
  sp_2d:
    id: pszoo/Link-v0
    kwargs: {obs_model: 2DSP, history: 2}
algorithms:
  trpo_history:
    algo: trpo
    hyper: {policy: history, num_envs: 4, horizon: 500, sub_agents: null}
