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
# REDUCED for the shared 2-core machine (5 engineers, load 7-11, 2026-12-17): 3 seeds (0-2; thesis: 20),
# 100 iterations = 6 400 episodes per run, and of the optimizers only CAS-MORE, MORE-LS, CMA-ES and
# cas_more_eps_bbo were run (`--algos cas_more cas_more_eps_bbo more_ls cma_es`): MORE (least-squares surrogate here) coincides with MORE-LS
# up to round-off (README deviations), xNES and BBRL did not fit the slot. The mean is evaluated on
# 16 episodes every 5th iteration (and at the end).
# WHY CAS-MORE (episodic preset) STAYS AT 0 % WHILE CMA-ES SUCCEEDS (issue 13, measured 2026-12-17):
# - Not the reward's cliff and not the noise: along the straight line from the zero ProMP to a
#   successful swing (16 noisy episodes per point) the expected return rises smoothly inside
#   condition 3, 2.77 -> 4.58 (the landing point moves from the robot's own half, x = +1.2, over the
#   net to x = -1.18), and jumps to ~14 (condition 4, 50 % success) only in the last 5 %; there is no
#   valley. The slope along that path is shallow: +1.8 over a parameter distance of 2.96 (~10 initial stds).
# - The trust regions: with the episodic preset (eps_mu 0.05, eps_sigma 0.005) the mean climbs that
#   ramp by ~0.005 per iteration (2.76 -> 3.21 in 100 iterations, seed 0 here; the issue's 3.3 after
#   400 at std 1.0) and never reaches condition 4. The same CAS-MORE with Table B.1's trust regions
#   for n = 14 (eps_mu 0.5, eps_sigma 0.024; row cas_more_eps_bbo) crosses it (seed 1 probe, std 0.3:
#   mean return 10.9 and 9 % sample success after 80 iterations, rising). CMA-ES (rank-based, its own
#   step size) crosses it within ~40 iterations.
# - Initial std: 1.0 makes 98 % of the first samples miss (above), which slows every optimizer; 0.3
#   is used here for all of them.
# - What success counts: landing in the last 10 cm of the far half (x <= -1.27) — as the thesis.
#   A fixed (non-contextual) swing's success is bounded by the ball-speed noise: last session's
#   estimate for the documented swing was ~67 % (landing x std 4.3 cm, 95 % of it set by the noise);
#   CMA-ES's final mean below reaches 81 % on 16 episodes, so less speed-sensitive swings exist and
#   the thesis's ~90 % is not ruled out by the task.
# RESULTS (seeds 0 / 1 / 2, 100 iterations x 64, final iteration; the leaderboard has the curves;
# seed 0 at load ~12, 560-1090 s per run; seeds 1-2 on the quiet machine at 18:00 UTC, 82-102 s):
#   CMA-ES: 61 / 56 / 56 % sample success, the mean 81 / 31 / 38 % (16 episodes), return of the mean
#   15.1 / 6.75 / 7.78 — the thesis's ~60 % for CMA-ES; CAS-MORE (episodic preset): 0 % in every seed,
#   return of the mean 3.21 / 3.11 / 3.12 — the thesis's ~90 % for CAS-MORE is not reproduced with
#   its episodic trust regions at this budget. cas_more_eps_bbo (Table B.1 trust regions): 25 / 14 /
#   13 % sample success, the mean 38 / 44 / 19 % (return 11.2 / 9.73 / 5.64), first successes at ~70
#   iterations and still rising at 100. MORE-LS (episodic preset): 4.7 / 0 / 1.6 % sample success,
#   the mean 0 % (return 3.55 / 3.45 / 3.50).
name: table_tennis
description: thesis Fig. 5.9 — 7-DoF WAM forehand smash, ball x-velocity noisy, 14 parameters (App. B.5.2)
seeds: 3
budget: 19200                      # episodes per run = 300 iterations x 64 (session 4; the 100-iteration runs stay at 6400)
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
