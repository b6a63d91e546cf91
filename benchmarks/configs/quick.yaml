# quick: every algorithm family once on the hole reacher and on one BBOB function.
# What `make bench` runs (`pszoo bench benchmarks/configs/quick.yaml` then `pszoo leaderboard`).
# Reduced on purpose: 5 seeds, 100 iterations of 64 episodes on the hole reacher (the thesis runs
# 20 seeds), 1000·n evaluations on BBOB f8 (the thesis: 10 000·n with restarts). About 1–2 minutes
# on 2 cores.
name: quick
description: all algorithm families on hole reacher (dense, deterministic) + BBOB f8 (Rosenbrock) 5-D
seeds: 5
budget: 6400                       # evaluations (episodes / function evaluations) per run
eval: {every: 1, episodes: 1}      # the mean of the search distribution, every iteration
tasks:
  hole_reacher:
    id: pszoo/HoleReacherProMP-v0
    kwargs: {reward: dense, noisy: false}
    sigma0: 1.0                    # initial std of every algorithm (thesis Table B.2: 1.0)
    hyper: {popsize: 64}           # 64 samples per iteration (thesis 5.5.2)
  bbob_f8:
    id: bbob/f8-d5-i1              # Rosenbrock, 5-D, instance 1; return = -(f - f_opt)
    budget: 5000
    sigma0: 2.0                    # default population sizes (Table B.1 / pycma)
algorithms:
  cma_es: {}
  xnes: {}
  more:
    per_task: {hole_reacher: {hyper: {preset: episodic}}}
  more_ls:
    per_task: {hole_reacher: {hyper: {preset: episodic}}}
  cas_more:
    per_task: {hole_reacher: {hyper: {preset: episodic}}}
  bbrl_ppo:
    tasks: [hole_reacher]          # BBRL is an episodic-RL method; the thesis does not run it on BBOB
    hyper: {preset: episodic}      # the paper's normalised-return advantages
  bbrl_trpl:
    tasks: [hole_reacher]
    hyper: {preset: episodic}
