# Thesis Fig. 5.9: 7-DoF WAM forehand smash, ball x-velocity noisy, 14 parameters (App. B.5.2).
# Noisy environment, sparse-in-time reward (the thesis setting for all MuJoCo tasks).
# Algorithms and hyper-parameters as in hole_reacher.yaml (thesis 5.5.2, Tables B.1/B.2): 64
# samples per iteration, MORE family with the episodic preset, BBRL with Table B.2, initial std 0.3 (below),
# initial mean 0.
# Initial std 0.3, not 1.0 (issue 13 investigation, 2026-12-17, measured on the noisy task): the zero
# ProMP (the start posture) already blocks every ball (64 of 64 hit; it drops back onto the robot's
# own half, x ~ +1.2, condition 3, return 2.77), while N(0, 1.0^2) samples miss 98 % of the balls
# (condition 1, reward <= 0.2 minus the action cost: mean -1.2), so the first iterations see almost
# no signal; with 0.3, 14 % hit. pycma's sanity test uses 0.4.
# REDUCED for the shared 2-core machine (5 engineers, load 7-11, 2026-12-17): 2 seeds (thesis: 20),
# 100 iterations = 6 400 episodes per run, and of the optimizers only CAS-MORE, MORE-LS, CMA-ES and
# cas_more_eps_bbo were run (`--algos cas_more cas_more_eps_bbo more_ls cma_es`): MORE (least-squares surrogate here) coincides with MORE-LS
# up to round-off (README deviations), xNES and BBRL did not fit the slot. The mean is evaluated on
# 16 episodes every 5th iteration (and at the end). RESULTS: running (2026-12-17 16:00 UTC), see the leaderboard.
name: table_tennis
description: thesis Fig. 5.9 — 7-DoF WAM forehand smash, ball x-velocity noisy, 14 parameters (App. B.5.2)
seeds: 2
budget: 6400                       # episodes per run = 100 iterations x 64
eval: {every: 5, episodes: 16}
tasks:
  table_tennis:
    id: pszoo/TableTennisProMP-v0
    kwargs: {noisy: true, n_threads: 1}   # one rollout thread: the runner parallelises over trials
    sigma0: 0.3
    hyper: {popsize: 64}
algorithms:
  cas_more: {hyper: {preset: episodic}}
  # CAS-MORE with Table B.1's (BBO) trust regions for n = 14 instead of the episodic preset's 0.05 / 0.005
  # (issue 13 investigation; not a thesis curve): eps_mu 0.5, eps_sigma 1.5 / (10 + 14^1.5) = 0.024
  cas_more_eps_bbo: {algo: cas_more, hyper: {preset: episodic, eps_mu: 0.5, eps_sigma: 0.024}}
  more: {hyper: {preset: episodic}}
  more_ls: {hyper: {preset: episodic}}
  cma_es: {}
  xnes: {}
  bbrl_ppo: {hyper: {preset: episodic}}     # the paper's normalised-return advantages
  bbrl_trpl: {hyper: {preset: episodic}}
