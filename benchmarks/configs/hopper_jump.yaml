# Thesis Fig. 5.13: Hopper jumps onto a box, box distance and height noisy, 9 parameters (App. B.5.4).
# Noisy environment, sparse-in-time reward (the thesis setting for all MuJoCo tasks).
# Algorithms and hyper-parameters as in hole_reacher.yaml (thesis 5.5.2, Tables B.1/B.2): 64
# samples per iteration, MORE family with the episodic preset, BBRL with Table B.2, initial std 1.0,
# initial mean 0.
# REDUCED for the shared 2-core machine (5 engineers, load 5-12, 2026-12-17): 60 iterations = 3,840
# episodes per run; CAS-MORE and CMA-ES 5 seeds (0-4; thesis: 20), MORE-LS 3 seeds (0-2); of the
# optimizers only these three were run (`--algos cas_more more_ls cma_es`): MORE (least-squares
# surrogate here) coincides with MORE-LS up to round-off (README deviations), xNES and BBRL did not
# fit the slot. The mean is evaluated on 16 episodes every 5th iteration (and at the end). Seed 0 took
# 970-1450 s per run at load ~12; seeds 1-2 107-225 s (17:36-18:11 UTC); seeds 3-4 117-170 s (19:52-
# 20:02 UTC, load ~5, one run at a time at nice 10).
# RESULTS (60 iterations x 64, final iteration): CMA-ES finds standing landings on the box in seed 0
# only (of 5): 95 % sample success, the mean 100 % (16 noisy episodes; its recorded metrics: foot on the box
# top 1.0, no other part on the box, healthy, torso 1.17 m), return of the mean 16.3; in seeds 1-4 it
# stays at 0 % (returns 3.22 / 4.30 / 3.84 / 3.95). CAS-MORE (episodic preset): 3 / 3 / 0 / 0 / 0 %
# sample success, the mean 0 % (returns 3.69 / 3.13 / 2.07 / 1.19 / 3.53: jumps that reach the box with
# the leg on it); MORE-LS: 0 % (3.33 / 3.59 / 3.28). The thesis's "CAS-MORE and MORE-LS solve it,
# CMA-ES fails under noise" does not hold at this budget (nobody solves it reliably in 60 iterations).
# Frames of CMA-ES's mean were not rendered (the runner does not store the final mean's parameters).
name: hopper_jump
description: thesis Fig. 5.13 — Hopper jumps onto a box, box distance and height noisy, 9 parameters (App. B.5.4)
seeds: 5
budget: 3840                       # episodes per run = 60 iterations x 64
eval: {every: 5, episodes: 16}
tasks:
  hopper_jump:
    id: pszoo/HopperJumpProMP-v0
    kwargs: {noisy: true, n_threads: 1}   # one rollout thread: the runner parallelises over trials
    sigma0: 1.0
    hyper: {popsize: 64}
algorithms:
  cas_more: {hyper: {preset: episodic}}
  more: {hyper: {preset: episodic}}
  more_ls: {hyper: {preset: episodic}}
  cma_es: {}
  xnes: {}
  bbrl_ppo: {hyper: {preset: episodic}}     # the paper's normalised-return advantages
  bbrl_trpl: {hyper: {preset: episodic}}
