# Issue 27, step-based table: SB3 SAC and TD3 with HerReplayBuffer on gymnasium-robotics' own Fetch
# envs (pszoo/Fetch<Task>-v0 = Fetch<Task>-v4 through the MuJoCo-4 shim: dict observations, sparse
# reward -1/0 per step, random goals, 50 steps per episode), the setup Fetch users run. Its own table:
# random goals and per-step learning, unlike fetch.yaml's fixed-goal ProMP problem.
# Hyper-parameters: SB3's defaults (preset sb3) with the FetchReach settings of rl-baselines3-zoo's
# her.yml (HER future strategy with 4 sampled goals, gamma 0.95, lr 1e-3, batch 256, [64, 64] networks,
# 1000 warm-up steps); one gradient step per env step; no observation normalisation (HER relabels raw
# goals). SAC's entropy coefficient auto; TD3 explores with Gaussian action noise of std 0.1 (the
# zoo's TD3 noise).
# BUDGETS, REDUCED for the 2-core machine (one SB3 learner with HER runs ~60-100 env steps per
# CPU-second here): 10 000 env steps on Reach (the zoo trains FetchReach for 20 000), 20 000 on Push,
# 10 000 on Slide and PickAndPlace (the zoo trains those three for ~1e6: these rows show the start of
# learning, not its end); 5 seeds (0-4). Evaluation: the deterministic policy on 8 random-goal episodes every 2 000 steps.
# RESULTS (5 seeds; the deterministic policy's success on 8 random-goal episodes at the end / the
# samples' success rate over the last 2 000 steps): Reach (10 000 steps): TD3 + HER 100 / 100 / 62.5 /
# 100 / 87.5 % (samples 33-98 %), SAC + HER 37.5 / 0 / 75 / 87.5 / 37.5 % (samples 0-33 %): TD3 learns
# Reach within the budget, SAC is still learning. Push (20 000), PickAndPlace (10 000): 0-12.5 % for
# both learners and 0-10 % of the samples — the level of episodes whose random goal already lies at
# the object's start (one of 8 episodes); nothing is learned yet at these budgets. Slide (10 000):
# 0 % everywhere.
name: fetch_step
description: gymnasium-robotics Fetch Reach / Push / Slide / PickAndPlace, step-based, SB3 SAC and TD3 + HER (sparse reward, random goals)
seeds: 5
budget: 20000                      # env steps per run (Reach: 10 000)
eval: {every: 1, episodes: 8}      # every iteration = report_every env steps
tasks:
  reach:
    id: pszoo/FetchReach-v0
    budget: 10000
  push:
    id: pszoo/FetchPush-v0
  slide:
    id: pszoo/FetchSlide-v0
    budget: 10000
  pick_and_place:
    id: pszoo/FetchPickAndPlace-v0
    budget: 10000
algorithms:
  sb3_sac:
    hyper: &her
      preset: sb3
      report_every: 2000
      replay_buffer_class: HerReplayBuffer
      replay_buffer_kwargs: {n_sampled_goal: 4, goal_selection_strategy: future}
      gamma: 0.95
      learning_rate: 0.001
      batch_size: 256
      learning_starts: 1000
      net_arch: [64, 64]
  sb3_td3:
    hyper:
      <<: *her
      init_std: 0.1                # Gaussian exploration noise (normalised actions)
