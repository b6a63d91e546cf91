# Thesis Fig. 6.3: the multi-arm hole reacher (thesis 6.1.3), factorized (block-diagonal) CAS-MORE
# against CAS-MORE with the full quadratic model. 15 ProMP parameters per arm (3 basis x 5 joints);
# Table 6.1's model sizes: 4 arms (60-D): block 541 / full 1891 coefficients; 8 arms (120-D):
# 1081 / 7381. The thesis's legend gives "samples per iteration / reward-buffer size" per curve but
# the text does not state the numbers; here: factorized 64 / 1.5 x its block model's coefficients
# (812 for 4 arms, 1622 for 8), and CAS-MORE with the same samples and buffer (fewer samples than
# the full model's coefficients, as the thesis's low-sample curve; CAS-MORE then fits the richest
# model the buffer supports, thesis 5.4.2: the diagonal one).
# Initial std 0.1, not Table B.2's 1.0 (the thesis does not state Fig. 6.3's): with 1.0 every sample
# of the 4-arm task collides within ~30 steps (measured: 64 of 64, mean length 31), the sparse reward
# is then 0.25 exp(-d) ~ 1e-3 everywhere; with 0.1, 44 % of the first samples collide.
# Preset "bbo" (Table B.1: eps_mu 0.5, eps_sigma 1.5/(10 + n^1.5), ROBUST target normalisation) with
# 64 samples, not the chapter-5 "episodic" preset (standard normalisation): the thesis does not
# state Fig. 6.3's, and with the episodic one nothing is learned (measured 2026-12-17, 4 arms, seed
# 0: the mean's return 0.2540 -> 0.2552 in 300 iterations; with eps_mu 0.5 / eps_sigma 0.05 but
# standard normalisation 0.2540 -> 0.2541 in 150). At the upright start the end-effectors are
# d ~ 5.5 m from their goals, so the distance term exp(-d) varies by ~4e-4 per 10 cm while a
# colliding sample loses 0.25: standardised targets are dominated by the collisions, the robust
# normalisation (thesis App. B.2, penalty-based rewards) clips them and lets the distance through
# (bbo preset: 0.254 -> 0.405 in 150 iterations, rising).
# REDUCED for the shared 2-core machine: 4 arms 300 iterations x 64 samples (19 200 episodes), 5
# seeds (the thesis's count); 8 arms 200 iterations (12 800 episodes), 3 seeds (run with
# --tasks eight_arms --seeds 0:3). Not run: CAS-MORE with enough samples for the full model (4 arms:
# buffer 2 837, ~2.4 s of least squares per iteration here; 8 arms: 11 072 for 7 381 coefficients).
# Table 6.1's sizes beside measured ms/iter: python -m benchmarks.perf.multi_arm_models.
# RESULTS (2026-12-17, load 12-14; final iteration): 4 arms, 5 seeds: return of the mean factorized
# 0.49-0.88 (median 0.69; end-effectors 0.28-1.16 m above the ground, from 5 m) vs CAS-MORE (same 64 /
# 812, diagonal model) 0.42-0.49 (1.04-1.38 m): both learn, factorized ahead. Optimizer time per
# iteration in these runs: factorized 137-204 ms, CAS-MORE (diagonal) 24-34 ms. 8 arms (200
# iterations): factorized collapses in all 3 seeds (final mean return 0.002-0.003, every sample
# colliding), CAS-MORE 0.26 (seed 0): with the bbo trust regions the 8-arm block model steps into
# collisions; the 8-arm claim does not hold at this setting (not tuned further: no CPU left).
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
