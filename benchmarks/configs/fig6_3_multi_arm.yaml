# Thesis Fig. 6.3: the multi-arm hole reacher (thesis 6.1.3), factorized (block-diagonal) CAS-MORE
# against CAS-MORE with the full quadratic model. 15 ProMP parameters per arm (3 basis x 5 joints);
# Table 6.1's model sizes: 4 arms (60-D): block 541 / full 1891 coefficients; 8 arms (120-D):
# 1081 / 7381. The thesis's legend gives "samples per iteration / reward-buffer size" per curve but
# the text does not state the numbers; here: factorized 64 / 812 (its default buffer,
# 1.5 x 541), CAS-MORE full with the same 64 / 812 (fewer samples than coefficients, as the
# thesis's third curve), initial std 1.0 (Table B.2), episodic preset.
# REDUCED for the shared 2-core machine: 4 arms only, 60 iterations x 64 samples (3 840 episodes),
# 2 seeds (thesis: 5 seeds, 4 and 8 arms, longer runs). The 8-arm full model (7381 coefficients,
# buffer 11 072) would cost about a minute of least squares per iteration here; on a bigger machine
# add `eight_arms: {id: pszoo/MultiHoleReacherProMP-v0, kwargs: {n_arms: 8}, sigma0: 1.0,
# hyper: {popsize: 64}}` with blocks of 8 x 15 (Table 6.1 sizes: python -m benchmarks.perf.multi_arm_models).
name: fig6_3_multi_arm
description: thesis Fig. 6.3 — multi-arm hole reacher, factorized (block-diagonal) vs full-model CAS-MORE
seeds: 2
budget: 3840                       # episodes per run = 60 iterations x 64
eval: {every: 5, episodes: 1}
tasks:
  four_arms:
    id: pszoo/MultiHoleReacherProMP-v0
    kwargs: {n_arms: 4}
    sigma0: 1.0
    hyper: {popsize: 64}
algorithms:
  factorized_more:
    hyper: {preset: episodic, blocks: [15, 15, 15, 15], buffer_size: 812}
  cas_more:
    hyper: {preset: episodic, buffer_size: 812}
