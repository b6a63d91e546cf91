# Thesis Fig. 6.3: the multi-arm hole reacher (thesis 6.1.3), factorized (block-diagonal) CAS-MORE
# against CAS-MORE with the full quadratic model. 15 ProMP parameters per arm (3 basis x 5 joints);
# Table 6.1's model sizes: 4 arms (60-D): block 541 / full 1891 coefficients; 8 arms (120-D):
# 1081 / 7381. The thesis's legend gives "samples per iteration / reward-buffer size" per curve but
# the text does not state the numbers (only: the factorized and the full model both fitted on more
# samples than parameters, plus the full model on as few samples as the factorized one). Here:
# factorized 64 / 1.5 x its block model's coefficients (812 for 4 arms, 1622 for 8); CAS-MORE with
# the same samples and buffer (`cas_more`: fewer samples than the full model's coefficients, so it
# fits the richest model the buffer supports, thesis 5.4.2: the diagonal one); and `cas_more_full`,
# 64 / 2837 = 1.5 x the full model's 1891 coefficients (4 arms only; the full model from iteration
# 33 on). 8 arms' full model (7381 coefficients, buffer 11 072) is not run.
# Initial std 0.1 for 4 arms, 0.05 for 8 (the thesis does not state Fig. 6.3's): with Table B.2's
# 1.0 every 4-arm sample collides within ~30 steps; measured share of 64 colliding N(0, std^2)
# samples (arm-arm contacts): 4 arms 44 % at 0.1, 27 % at 0.05; 8 arms (the bases stand closer)
# 97 % at 0.1, 56 % at 0.05, 11 % at 0.03. With 0.1, 8-arm runs collapse for this reason (from
# iteration ~10 on every sample collides; final return of the mean: factorized 0.002-0.003, CAS-MORE
# 0.005-0.009 in two seeds, 0.26 in one); those runs are not on the page.
# Preset "bbo" (Table B.1: eps_mu 0.5, eps_sigma 1.5/(10 + n^1.5), ROBUST target normalisation) with
# 64 samples, not the chapter-5 "episodic" preset (standard normalisation): the thesis does not
# state Fig. 6.3's, and with the episodic one nothing is learned (measured, 4 arms, seed 0: the
# mean's return 0.2540 -> 0.2552 in 300 iterations; with eps_mu 0.5 / eps_sigma 0.05 but standard
# normalisation 0.2540 -> 0.2541 in 150). At the upright start the end-effectors are d ~ 5.5 m from
# their goals, so exp(-d) varies by ~4e-4 per 10 cm while a colliding sample loses 0.25:
# standardised targets are dominated by the collisions, the robust normalisation (thesis App. B.2)
# clips them and lets the distance through.
# BUDGET, REDUCED for the shared 2-core machine: 4 arms 300 iterations x 64 (19 200 episodes), 8 arms
# 200 (12 800), 5 seeds each (the thesis's count). A run costs 1-2 CPU-minutes (8 arms, cas_more_full)
# to 4-7 (4-arm factorized / cas_more).
# RESULTS (final iteration, return of the mean; end-effector height above the ground, arm mean,
# from ~5 m):
#   4 arms (5 seeds, 300 iterations): factorized 0.882 / 0.489 / 0.685 / 0.642 / 0.688 (IQM 0.672
#   [0.54, 0.82]; end-effectors 0.28-1.16 m); CAS-MORE full model (64 / 2837) 0.571 / 0.473 / 0.580 /
#   0.538 / 0.593 (0.563 [0.495, 0.589]; 0.83-1.18 m); CAS-MORE with the same samples (64 / 812,
#   diagonal model) 0.435 / 0.470 / 0.418 / 0.491 / 0.483 (0.462 [0.424, 0.488]; 1.04-1.38 m). The
#   thesis's picture: factorized at least as good as the full model (CIs overlap, factorized ahead
#   in every seed) and ahead of the low-sample CAS-MORE.
#   8 arms (5 seeds, 200 iterations, initial std 0.05): no collapse any more, but hardly any
#   learning at this budget: factorized 0.278 / 0.277 / 0.261 / 0.273 / 0.271 (IQM 0.274; gain over
#   the first iteration 0.021 [0.013, 0.026]; end-effectors 3.0-4.2 m), CAS-MORE (64 / 1622,
#   diagonal) 0.287 / 0.270 / 0.262 / 0.264 / 0.284 (0.273): not significant. More iterations are
#   the next step (both still rising at 200).
# Optimizer time per iteration as recorded in the runs (machine load varied between runs, so these are
# not a comparison): factorized 4 arms 137-204 ms, cas_more_full 84-217 ms, cas_more (diagonal) 24-34 ms;
# the same-run block vs full comparison is python -m benchmarks.perf.multi_arm_models (Table 6.1's sizes
# are on the page per group).
name: fig6_3_multi_arm
description: thesis Fig. 6.3 — multi-arm hole reacher, factorized (block-diagonal) vs full-model CAS-MORE
seeds: 5
budget: 19200                      # episodes per run = 300 iterations x 64 (8 arms: 200, per task)
eval: {every: 5, episodes: 1}
tasks:
  four_arms:
    id: pszoo/MultiHoleReacherProMP-v0
    kwargs: {n_arms: 4}
    sigma0: 0.1
    hyper: {popsize: 64}
  eight_arms:
    id: pszoo/MultiHoleReacherProMP-v0
    kwargs: {n_arms: 8}
    budget: 12800                  # 200 iterations x 64
    sigma0: 0.05                   # not 0.1: 8 arms stand closer, 97 % of N(0, 0.1^2) samples collide (header)
    hyper: {popsize: 64}
algorithms:
  factorized_more:
    per_task:
      four_arms: {hyper: {preset: bbo, blocks: [15, 15, 15, 15], buffer_size: 812}}
      eight_arms: {hyper: {preset: bbo, blocks: [15, 15, 15, 15, 15, 15, 15, 15], buffer_size: 1622}}
  cas_more:
    per_task:
      four_arms: {hyper: {preset: bbo, buffer_size: 812}}
      eight_arms: {hyper: {preset: bbo, buffer_size: 1622}}
  # the thesis's full-model curve: CAS-MORE with more samples in its buffer than the full model's
  # coefficients (4 arms: 1 891; buffer 1.5 x = 2 837, the full model from iteration 33 on); 64
  # samples per iteration like the others (same budget). 8 arms (7 381 coefficients, buffer 11 072)
  # is not run: its least squares do not fit this machine.
  cas_more_full:
    algo: cas_more
    tasks: [four_arms]
    per_task:
      four_arms: {hyper: {preset: bbo, buffer_size: 2837}}
