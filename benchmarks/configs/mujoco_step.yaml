# Thesis Figs. 5.9 / 5.11 / 5.13, step-based rows: SB3 PPO, TD3 and SAC on the MuJoCo step twins
# (pszoo/TableTennis-v1, BeerPong-v1, HopperJump-v0: one control step per env step, obs = q, q_dot,
# t/T of the MP-driven joints, action = normalised torques), noisy as in table_tennis.yaml /
# beerpong.yaml / hopper_jump.yaml (the thesis setting), the same physics, noise and reward as the
# ProMP tasks the optimizers solve. Metrics as the optimizers': return of the deterministic policy
# (8 episodes after every iteration), success rate of the episodes (the tasks report no collision
# metric; an instability ends the episode, invalid and unsuccessful).
# The status lines below were measured on the former twins pszoo/TableTennis-v0 and BeerPong-v0
# (deprecated, still registered with their old semantics: arm-table contact invalid; beerpong with
# exactly one bounce and a narrow bouncy cup); HopperJump-v0 is unchanged. To reproduce them, run a
# copy of this file with those two ids set back to -v0.
# Hyper-parameters: the learners' `thesis` preset = Table B.2 (PPO 16 000 samples per iteration,
# minibatch 512, 10 epochs, lr 3e-4, GAE 0.95, clip 0.2 / critic clip 0.2, [256, 256] tanh,
# VecNormalize obs + reward, initial std 0.6; TD3 batch 256, buffer 1e6, polyak 5e-3, lr 3e-4,
# [256, 256] ReLU, warm-up 25 000, exploration std 0.1).
# REDUCED for 2 shared cores: 2 seeds (thesis: 20) and 32 000 env steps per run = 2 PPO iterations
# (thesis: millions of steps); TD3 makes 7 000 updates after its 25 000-step warm-up and reports
# every 4 000 steps. At this budget the rows show where the step-based learners start, not where
# they end.
# SAC (Table B.2: batch 256, buffer 1e6, polyak 5e-3, lr 3e-4, [256, 256] ReLU, warm-up 10 000,
# initial std 1.0, auto entropy) runs at a smaller budget: 20 000 env steps (10 000 updates
# after the warm-up), `pszoo bench benchmarks/configs/mujoco_step.yaml --algos sb3_sac --seeds 0 1
# --budget 20000` (~3-5 CPU-minutes per run, ~14 for the three tasks; what the 2 shared cores allowed);
# its rows are their own table group (budget 20 000 steps). A plain `pszoo bench` of this config
# would run SAC at 32 000 steps (not done).
# RESULTS (on the former twins TableTennis-v0 / BeerPong-v0 and on HopperJump-v0; deterministic return of
# the final policy, seeds 0 / 1): PPO and TD3 at 32 000 steps, SAC at 20 000. Table tennis: PPO 0.113 /
# 0.112, TD3 -2.18 / -1.71, SAC -1.16 / -0.92; beerpong: PPO -0.49 / -0.17, TD3 -1.00 / -1.77, SAC -69.8 /
# -44.5; hopper jump: PPO -0.19 / -0.22, TD3 0.49 / 0.64, SAC -0.22 / -0.22. No episode of any run
# succeeds. A PPO run costs ~1-1.5 CPU-minutes, TD3 ~2, SAC ~3-5. The -v1 twins of table tennis and
# beerpong are not run at these budgets.
name: mujoco_step
description: thesis Figs. 5.9 / 5.11 / 5.13 step-based baselines — SB3 PPO / TD3 (2 seeds, 32 000 env steps) and SAC (2 seeds, 20 000 env steps) on the MuJoCo step twins (noisy), REDUCED budgets
seeds: 2
budget: 32000                       # env steps per run
eval: {every: 1, episodes: 8}       # deterministic policy after every iteration, 8 noisy episodes
db: results/mujoco_step.sqlite
tasks:
  table_tennis:
    id: pszoo/TableTennis-v1
    kwargs: {noisy: true}
  beerpong:
    id: pszoo/BeerPong-v1
    kwargs: {noisy: true}
  hopper_jump:
    id: pszoo/HopperJump-v0
    kwargs: {noisy: true}
algorithms:
  sb3_ppo: {hyper: {preset: thesis}}
  sb3_sac: {hyper: {preset: thesis, report_every: 4000}}
  sb3_td3: {hyper: {preset: thesis, report_every: 4000}}
