# Thesis Fig. 5.7, step-based rows: SB3 PPO / SAC / TD3 on the hole reacher's step twin
# (pszoo/HoleReacher-v0: one control step per env step, obs = q, q_dot, t/T), dense reward,
# deterministic hole depth — the same task as hole_reacher.yaml's dense_deterministic.
# Hyper-parameters: the learners' `thesis` preset = Table B.2 (PPO 16 000 samples per iteration,
# minibatch 512, 10 epochs, lr 3e-4, GAE 0.95, clip 0.2 / critic clip 0.2, [256, 256] tanh,
# VecNormalize obs + reward, initial std 0.6; SAC / TD3 batch 256, buffer 1e6, polyak 5e-3,
# lr 3e-4, [256, 256] ReLU, warm-up 10 000 / 25 000, initial std 1.0 / exploration std 0.1).
# REDUCED for 2 shared cores (about 25 CPU-minutes in all): 3 seeds (thesis: 20) and 30 000 env
# steps = 150 episodes per run (thesis: 12 800 episodes = 2.56 M env steps): PPO makes 2 iterations
# (SB3 collects whole 16 000-step rollouts, so 32 000 steps), SAC 20 000 updates after its warm-up,
# TD3 5 000. Budgets are env steps (the optimizers' tables count episodes of 200 steps). SAC / TD3
# report (one leaderboard iteration) every 2 500 steps.
# All 9 runs are in leaderboard/data/hole_reacher_step.json.gz. Cost: a SAC run ~12 CPU-minutes (its
# 20 000 updates at ~30 ms each), TD3 ~3, PPO ~4.
name: hole_reacher_step
description: thesis Fig. 5.7 step-based baselines — SB3 PPO / SAC / TD3 on the hole reacher step twin (dense, deterministic), REDUCED budgets
seeds: 3
budget: 30000                       # env steps per run
eval: {every: 1, episodes: 1}       # deterministic policy after every iteration (deterministic task: 1 episode)
tasks:
  dense_deterministic:
    id: pszoo/HoleReacher-v0
    kwargs: {reward: dense, noisy: false}
algorithms:
  sb3_ppo: {hyper: {preset: thesis}}
  sb3_sac: {hyper: {preset: thesis, report_every: 2500}}
  sb3_td3: {hyper: {preset: thesis, report_every: 2500}}
