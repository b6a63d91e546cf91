# Thesis Fig. 5.9: 7-DoF WAM forehand smash, ball x-velocity noisy, 14 parameters (App. B.5.2).
# Task: pszoo/TableTennisProMP-v1, the thesis's definition (the arm touching the table is physics
# only; App. B.5.2 has no rule that ends such an episode).
# Noisy environment, sparse-in-time reward (the thesis setting for all MuJoCo tasks).
# Algorithms and hyper-parameters as in hole_reacher.yaml: 64 samples per iteration, MORE family
# with the episodic preset, BBRL with Table B.2, initial std 0.3 (below), initial mean 0.
# CAS-MORE's trust regions: the thesis states them for all its episodic-RL experiments (5.5.1, "for
# more careful exploration, we set eps_mu = 0.05 and eps_Sigma = 0.005 and draw 64 samples per
# iteration", standard target normalisation) = the `episodic` preset, the main `cas_more` row.
# Table B.1 (eps_mu 0.5, eps_Sigma 1.5/(10 + n^1.5)) is the thesis's default set for the BBOB
# benchmarks (App. B.3); the row `cas_more_eps_bbo` (100 iterations only) is a labelled variant.
# Initial std 0.3, not 1.0 (issue 13 investigation, measured on the noisy task): the zero ProMP (the
# start posture) already blocks every ball (it drops back onto the robot's own half, x ~ +1.2,
# condition 3, return 2.77), while N(0, 1.0^2) samples miss 98 % of the balls (condition 1), so the
# first iterations see almost no signal; with 0.3, 14 % hit. pycma's sanity test uses 0.4.
# BUDGET, REDUCED for the 2-core machine: 300 iterations x 64 = 19 200 episodes per run (the thesis's
# Fig. 5.9 iteration count is not in its text), CAS-MORE and CMA-ES with 10 seeds each (0-9; thesis: 20)
# on -v1 (a run costs ~4-6 CPU-minutes); MORE, MORE-LS, xNES and BBRL are not run on -v1 at this budget.
# The earlier -v0 runs (300 and 100 iterations) stay on the page as their own groups. The mean is
# evaluated on 16 episodes every 5th iteration.
# RESULTS on -v1 at 300 iterations x 64 (final iteration; the mean's success on 16 noisy episodes):
#   CAS-MORE (episodic) the mean 100 / 25 / 38 / 19 / 56 / 44 / 69 / 100 / 56 / 56 % (seeds 0-9), return
#   of the mean 18.1 / 8.4 / 11.7 / 6.1 / 12.0 / 11.9 / 12.9 / 18.1 / 11.8 / 12.2, solved (>= 50 %) in 6
#   of 10; CMA-ES the mean 50 / 56 / 75 / 56 / 75 / 56 / 44 / 44 / 69 / 31 %, return 9.8 / 11.1 / 14.4 /
#   10.7 / 14.4 / 11.0 / 10.6 / 9.0 / 13.2 / 6.8, solved in 7 of 10. Claims table (IQM of the samples'
#   success over 10 seeds): CAS-MORE 0.393 [0.28, 0.54], CMA-ES 0.612 [0.50, 0.68] — the thesis's ~90 %
#   for CAS-MORE is not reached at this budget (its best seeds' samples: 70 / 61 / 59 %); CMA-ES
#   matches the thesis's ~60 %. CAS-MORE's mean has the higher return (IQM 12.1 [10.1, 15] against
#   11.1 [9.6, 12.9]; CIs overlap).
# WHY CAS-MORE WAS AT 0 % AFTER 100 ITERATIONS: THE BUDGET (measured, issue 13):
# - Its first ~100 iterations shrink the search distribution until its samples hit the ball (seed
#   0: 8 % of the samples hit at iteration 0, 100 % from ~70 on) — the zero ProMP is a sharp peak
#   (hit) in a plain of misses; with eps_Sigma 0.005 the covariance shrinks slowly.
# - Then the mean climbs a smooth, shallow ramp inside condition 3 (the landing point moves from the
#   robot's own half over the net: seed 0, x +1.2 -> +0.27 by iteration 90; along the straight line
#   to a successful swing E[R] rises 2.77 -> 4.58 over ~10 initial stds, then jumps to ~14-17.5 at
#   condition 4; no valley), by at most sqrt(2 eps_mu) = 0.32 stds per iteration.
# - First successful samples at iterations 124 / 143 / 135 / 119 (seeds 0-3), 25 % at 174 / 191 /
#   186 / 157; seed 0 reaches 50 % at 219 and 91 % at 300. CMA-ES (rank-based, its own step size)
#   crosses within ~30 iterations (first success 26 / 29 / 26, 50 % at 67 / 71 / 73).
# - Not the reward's cliff, not the noise, not what success counts (the last 10 cm of the far half,
#   x <= -1.27, as the thesis): the thesis's trust regions need more than 100 iterations here; the
#   thesis's Fig. 5.9 iteration count is not in the text (its hole reacher ran 1000).
# The investigation above and the RESULTS below were measured on the former task,
# pszoo/TableTennisProMP-v0 (deprecated, still registered: the arm or racket touching the table or
# net ends the episode as invalid); they are not results of -v1. To reproduce them, run a copy of
# this file with the id set to pszoo/TableTennisProMP-v0.
# RESULTS on -v0 at 300 iterations x 64 (final iteration; sample success = share of the 64 samples that
# land in the target zone; the mean's success on 16 noisy episodes):
#   CAS-MORE (episodic, the thesis's setting): sample success 91 / 36 / 45 / 36 % (seeds 0-3), the
#   mean 94 / 50 / 69 / 6 %, return of the mean 17.0 / 10.9 / 14.1 / 4.84; seeds 1-3 still rising
#   (max so far 42 / 47 / 41 %) — the thesis's ~90 % is reached by seed 0 only at this budget.
#   CMA-ES: sample success 69 / 56 / 72 / 58 %, the mean 88 / 63 / 88 / 63 %, return of the mean
#   16.2 / 12.2 / 16.5 / 12.2; it plateaus at 55-85 % from ~70 iterations on — the thesis's ~60 %.
#   Claims table (IQM over the 4 seeds): CAS-MORE 0.406 [0.359, 0.906], CMA-ES 0.633 [0.562, 0.719].
# RESULTS at 100 iterations x 64 (budget 6 400, seeds 0 / 1 / 2): CMA-ES 61 / 56 / 56 % sample
# success (the mean 81 / 31 / 38 %); CAS-MORE (episodic) 0 % in every seed (return of the mean
# 3.21 / 3.11 / 3.12); cas_more_eps_bbo 25 / 14 / 13 % (the mean 38 / 44 / 19 %); MORE-LS
# (episodic) 4.7 / 0 / 1.6 % (the mean 0 %).
name: table_tennis
description: thesis Fig. 5.9 — 7-DoF WAM forehand smash, ball x-velocity noisy, 14 parameters (App. B.5.2)
seeds: 10
budget: 19200                      # episodes per run = 300 iterations x 64 (the 100-iteration -v0 runs stay at 6400)
eval: {every: 5, episodes: 16}
tasks:
  table_tennis:
    id: pszoo/TableTennisProMP-v1
    kwargs: {noisy: true, n_threads: 1}   # one rollout thread: the runner parallelises over trials
    sigma0: 0.3
    hyper: {popsize: 64}
algorithms:
  cas_more: {hyper: {preset: episodic}}
  # labelled variant, not a thesis curve (issue 13 investigation; run at 100 iterations only): CAS-MORE with
  # Table B.1's BBOB trust regions for n = 14, eps_mu 0.5, eps_sigma 1.5 / (10 + 14^1.5) = 0.024
  cas_more_eps_bbo: {algo: cas_more, hyper: {preset: episodic, eps_mu: 0.5, eps_sigma: 0.024}}
  more: {hyper: {preset: episodic}}
  more_ls: {hyper: {preset: episodic}}
  cma_es: {}
  xnes: {}
  bbrl_ppo: {hyper: {preset: episodic}}     # the paper's normalised-return advantages
  bbrl_trpl: {hyper: {preset: episodic}}
