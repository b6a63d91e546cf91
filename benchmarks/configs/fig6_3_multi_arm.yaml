# Thesis Fig. 6.3: the multi-arm hole reacher (thesis 6.1.3), factorized (block-diagonal) CAS-MORE
# against CAS-MORE with the full quadratic model. 15 ProMP parameters per arm (3 basis x 5 joints);
# Table 6.1's model sizes: 4 arms (60-D): block 541 / full 1891 coefficients; 8 arms (120-D):
# 1081 / 7381. The thesis's legend gives "samples per iteration / reward-buffer size" per curve but
# the text does not state the numbers; here: factorized 64 / 1.5 x its block model's coefficients
# (812 for 4 arms, 1622 for 8), and CAS-MORE with the same samples and buffer (fewer samples than
# the full model's coefficients, as the thesis's low-sample curve; CAS-MORE then fits the richest
# model the buffer supports, thesis 5.4.2: the diagonal one). Episodic preset. Initial std 0.1,
# not Table B.2's 1.0 (the thesis does not state Fig. 6.3's): with 1.0 every sample of the 4-arm
# task collides within ~30 steps (measured: 64 of 64, mean length 31), the sparse reward is then
# 0.25 exp(-d) ~ 1e-3 everywhere and both optimizers drift into collisions (a first run, 60
# iterations, 2-4 seeds: final mean return 8.9e-4 for both, every sample colliding); with 0.1, 44 %
# of the first samples collide.
# REDUCED for the shared 2-core machine: 60 iterations x 64 samples (3 840 episodes); 5 seeds (the
# thesis's count). Not run: CAS-MORE with enough samples for the full model (4 arms: buffer 2 837,
# ~2.4 s of least squares per iteration here; 8 arms: 11 072 for 7 381 coefficients). Table 6.1's
# sizes beside measured ms/iter: python -m benchmarks.perf.multi_arm_models.
name: fig6_3_multi_arm
description: thesis Fig. 6.3 — multi-arm hole reacher, factorized (block-diagonal) vs full-model CAS-MORE
seeds: 5
budget: 3840                       # episodes per run = 60 iterations x 64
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
    sigma0: 0.1
    hyper: {popsize: 64}
algorithms:
  factorized_more:
    per_task:
      four_arms: {hyper: {preset: episodic, blocks: [15, 15, 15, 15], buffer_size: 812}}
      eight_arms: {hyper: {preset: episodic, blocks: [15, 15, 15, 15, 15, 15, 15, 15], buffer_size: 1622}}
  cas_more:
    per_task:
      four_arms: {hyper: {preset: episodic, buffer_size: 812}}
      eight_arms: {hyper: {preset: episodic, buffer_size: 1622}}
