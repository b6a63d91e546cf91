# Thesis Fig. 5.7: hole reacher {dense, sparse} x {deterministic, noisy} (thesis 5.5.2.1, App. B.5.1).
# Algorithms and hyper-parameters of thesis 5.5.2 / Table B.1 / Table B.2: 64 samples per
# iteration; the MORE family with the episodic preset (eps_mu 0.05, eps_sigma 0.005, CAS-MORE
# alpha 0.1, standard target normalisation); BBRL with Table B.2 (100 epochs, minibatch 64, lr 1e-3 /
# 3e-4, clip 0.2 / eps 0.05, 0.005); initial std 1.0, initial mean 0.
# REDUCED for 2 cores: 10 seeds (thesis: 20) and 200 iterations = 12 800 episodes per run.
name: hole_reacher
description: thesis Fig. 5.7 — hole reacher, dense/sparse reward x deterministic/noisy depth
seeds: 10
budget: 12800                      # episodes per run = 200 iterations x 64
eval: {every: 2, episodes: 1}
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
    eval: {every: 2, episodes: 16}   # noisy depth: average the mean over 16 episodes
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
    eval: {every: 2, episodes: 16}
algorithms:
  cas_more: {hyper: {preset: episodic}}
  more: {hyper: {preset: episodic}}
  more_ls: {hyper: {preset: episodic}}
  cma_es: {}
  xnes: {}
  bbrl_ppo: {hyper: {preset: episodic}}     # the paper's normalised-return advantages
  bbrl_trpl: {hyper: {preset: episodic}}
