# Thesis Fig. 5.13: Hopper jumps onto a box, box distance and height noisy, 9 parameters (App. B.5.4).
# Noisy environment, sparse-in-time reward (the thesis setting for all MuJoCo tasks).
# Algorithms and hyper-parameters as in hole_reacher.yaml (thesis 5.5.2, Tables B.1/B.2): 64
# samples per iteration, MORE family with the episodic preset, BBRL with Table B.2, initial std 1.0,
# initial mean 0.
# BUDGET, REDUCED for the 2-core machine: 60 iterations = 3,840 episodes per run (the thesis gives no
# iteration count in its text); CAS-MORE, MORE-LS and CMA-ES with 10 seeds each (0-9; thesis: 20), a run
# costs ~1.5-2.5 CPU-minutes; MORE (2015), xNES and BBRL are not run at this budget. The mean is evaluated
# on 16 episodes every 5th iteration (and at the end).
# RESULTS (60 iterations x 64, final iteration): CMA-ES finds standing landings on the box in seed 0 only
# (of 10): 95 % sample success, the mean 100 % (16 noisy episodes; foot on the box top, no other part on
# the box, healthy, torso 1.17 m), return of the mean 16.3; in seeds 1-9 it stays at 0 % (returns
# 1.8-4.7). CAS-MORE (episodic preset): 0-3 % sample success, the mean 0 % in all 10 seeds (returns
# 1.2-4.0: jumps that reach the box with the leg on it); MORE-LS 0 % in all 10 (3.0-3.7). Solved: CMA-ES
# 1 of 10, CAS-MORE and MORE-LS 0 of 10. The thesis's "CAS-MORE and MORE-LS solve it, CMA-ES fails under
# noise" does not hold at this budget (nobody solves it reliably in 60 iterations).
name: hopper_jump
description: thesis Fig. 5.13 — Hopper jumps onto a box, box distance and height noisy, 9 parameters (App. B.5.4)
seeds: 10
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
