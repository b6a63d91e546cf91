# Thesis Fig. 5.7, the BBRL half: BBRL-PPO / BBRL-TRPL with Table B.2 (100 epochs, minibatch 64,
# lr 1e-3 / 3e-4, clip 0.2 / eps 0.05, 0.005; the paper's normalised-return advantages) on the four
# hole-reacher settings at the thesis's budget, 1000 iterations x 64 samples, 20 seeds.
# NOT RUN on the shared 2-core machine: one run took 470 s of optimizer time (BBRL-PPO, dense noisy,
# seed 0, 2026-12-17), so the 160 runs need ~21 core-hours. Results go to the same experiment as
# hole_reacher.yaml, so its leaderboard tables gain the two rows.
name: hole_reacher
description: thesis Fig. 5.7 — hole reacher, dense/sparse reward x deterministic/noisy depth, 1000 iterations x 64 samples
seeds: 20
budget: 64000                      # episodes per run = 1000 iterations x 64
eval: {every: 10, episodes: 1}
tasks:
  dense_deterministic:
    id: pszoo/HoleReacherProMP-v0
    kwargs: {reward: dense, noisy: false}
    sigma0: 1.0
    hyper: {popsize: 64}
  dense_noisy:
    id: pszoo/HoleReacherProMP-v0
    kwargs: {reward: dense, noisy: true}
    sigma0: 1.0
    hyper: {popsize: 64}
    eval: {every: 10, episodes: 16}   # noisy depth: average the mean over 16 episodes
  sparse_deterministic:
    id: pszoo/HoleReacherProMP-v0
    kwargs: {reward: sparse, noisy: false}
    sigma0: 1.0
    hyper: {popsize: 64}
  sparse_noisy:
    id: pszoo/HoleReacherProMP-v0
    kwargs: {reward: sparse, noisy: true}
    sigma0: 1.0
    hyper: {popsize: 64}
    eval: {every: 10, episodes: 16}
algorithms:
  bbrl_ppo: {hyper: {preset: episodic}}
  bbrl_trpl: {hyper: {preset: episodic}}
