# Issue 27: gymnasium-robotics' Fetch tasks as episodic ProMP tasks, fixed goal and object start
# (pszoo/Fetch<Task>ProMP-v0, task_seed 0: the non-contextual problem the thesis's optimizers solve).
# Task-space ProMP through the Fetch mocap: 5 basis functions per DoF (x, y, z; PickAndPlace also the
# gripper), 1.6 s phase of the 2 s episode, 0.1 m per unit weight, zero start at the gripper's reset
# position; return -d_T (- 0.5 * closest gripper-object distance with an object); success =
# gymnasium-robotics' _is_success at the last step (achieved goal within 5 cm of the goal).
# Algorithms as beerpong.yaml / hole_reacher.yaml: MORE family with the episodic preset, BBRL-PPO with
# its episodic preset, CMA-ES and xNES with their defaults; initial std 1.0 (10 cm), initial mean 0.
# Population 16 per iteration for every optimizer (the deterministic tasks need no large batches; an
# episode costs 20-70 ms of one core here).
# Budgets: chosen so the best optimizer plateaus. CMA-ES (popsize 16, sigma0 1) solves Reach within
# 5 iterations and its mean's return stays at -0.02 (2 cm) from iteration 10 to 40 (two 40-iteration
# seeds); a CMA-ES probe on Push pushed the box to 3 cm of the goal after 50 iterations. Budgets:
# Reach 15 iterations (240 episodes); Push, Slide and PickAndPlace 60 iterations (960 episodes; REDUCED:
# on Push the best optimizer is still improving there, 120 iterations would be the plateau budget).
# REDUCED for the 2-core machine: 5 seeds (0-4) per task and optimizer; an episode costs
# 20-70 ms of one core. The mean is evaluated on 1 episode (deterministic task) every 5th iteration
# and at the end.
# RESULTS (final iteration; "solved" = the mean reaches the goal): Reach (15 iterations): the mean of
# every MORE / CMA-ES / xNES run succeeds (final distance 2.0-4.0 cm; IQM return of the mean: MORE-LS
# -0.020, CAS-MORE -0.023, CMA-ES -0.026, xNES -0.033); BBRL-PPO's does not yet (-0.096, 0 of 5); the
# samples' success rate is still 4-19 % (the means plateau, the search distributions have not
# contracted). Push (60 iterations): no mean reaches the 5 cm threshold (CMA-ES -0.135, xNES -0.16,
# CAS-MORE -0.25, MORE-LS -0.315, BBRL-PPO -0.38); CMA-ES is still improving at the end. A hand-made
# push refined by 30 CMA-ES iterations solves it (0.5 cm, the docs' GIF). PickAndPlace (60
# iterations): CMA-ES grasps and places the box in 4 of 5 seeds (IQM return of the mean -0.050), MORE-LS
# in 1 of 5 (-0.18), xNES (-0.094), CAS-MORE (-0.095) and BBRL-PPO (-0.39) in none. Slide (60
# iterations): no mean succeeds (CMA-ES -0.29, xNES -0.37, MORE-LS -0.62, CAS-MORE -0.69, BBRL-PPO -0.80).
name: fetch
description: gymnasium-robotics Fetch Reach / Push / Slide / PickAndPlace, fixed goal, task-space ProMP (15 / 20 parameters), 16 samples per iteration, REDUCED budgets (Reach 15, others 60 iterations)
seeds: 5
budget: 960                        # episodes per run = 60 iterations x 16
eval: {every: 5, episodes: 1}
tasks:
  reach:
    id: pszoo/FetchReachProMP-v0
    sigma0: 1.0
    budget: 240                    # 15 iterations x 16
    hyper: {popsize: 16}
  push:
    id: pszoo/FetchPushProMP-v0
    sigma0: 1.0
    hyper: {popsize: 16}
  slide:
    id: pszoo/FetchSlideProMP-v0
    sigma0: 1.0
    hyper: {popsize: 16}
  pick_and_place:
    id: pszoo/FetchPickAndPlaceProMP-v0
    sigma0: 1.0
    hyper: {popsize: 16}
algorithms:
  cma_es: {}
  cas_more: {hyper: {preset: episodic}}
  more_ls: {hyper: {preset: episodic}}
  xnes: {}
  bbrl_ppo: {hyper: {preset: episodic}}
