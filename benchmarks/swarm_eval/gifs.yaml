# GIF gallery of the swarm leaderboard page: the trained policy (left) beside its baseline (right),
# same start. Render: python -m benchmarks.swarm_eval.render benchmarks/swarm_eval/gifs.yaml leaderboard/swarm/gifs
- file: rendezvous_global.gif
  task: pszoo/RendezvousGlobal-v0
  policy: leaderboard/swarm/checkpoints/rendezvous_global_nn_plus.pt
  baseline: consensus
  seed: 1
  steps: 240
  every: 3
  caption: "RendezvousGlobal-v0, 20 agents: NN+ (fig4_3a, 147 456 env steps) vs the consensus + PD controller."
- file: rendezvous_global_n100.gif
  task: pszoo/RendezvousGlobal-v0
  policy: leaderboard/swarm/checkpoints/rendezvous_global_nn_plus.pt
  baseline: consensus
  n_agents: 100
  seed: 1
  steps: 240
  every: 3
  caption: "RendezvousGlobal-v0 with 100 agents: the same NN+ policy, trained with 20, vs consensus + PD."
- file: rendezvous_local.gif
  task: pszoo/RendezvousLocal-v0
  policy: leaderboard/swarm/checkpoints/rendezvous_local_nn_plus.pt
  baseline: consensus
  seed: 1
  steps: 300
  every: 3
  caption: "RendezvousLocal-v0, 20 agents, d_c = 40 (edges: the comm graph): NN+ (swarm_eval_policies) vs consensus + PD."
- file: pursuit_global.gif
  task: pszoo/PursuitGlobal-v0
  policy: leaderboard/swarm/checkpoints/pursuit_global_nn_plus.pt
  baseline: voronoi
  seed: 1
  steps: 400
  every: 4
  caption: "PursuitGlobal-v0, 10 pursuers (blue) vs the Voronoi evader (red, twice as fast): NN+ (swarm_eval_policies) vs the Voronoi pursuit of Zhou et al."
- file: pursuit_local.gif
  task: pszoo/PursuitLocal-v0
  policy: leaderboard/swarm/checkpoints/pursuit_local_nn_plus_plus_245k.pt
  baseline: voronoi
  seed: 1
  steps: 400
  every: 4
  caption: "PursuitLocal-v0, 20 pursuers, d_c = 40, d_o = 20: NN++ (swarm_eval_policies, 245 760 env steps) vs Voronoi pursuit (given global information)."
- file: pursuit_multi.gif
  task: pszoo/PursuitMulti-v0
  policy: leaderboard/swarm/checkpoints/multi_nn_plus_2x.pt
  baseline: random
  seed: 1
  steps: 400
  every: 4
  caption: "PursuitMulti-v0, 50 pursuers, 5 respawning evaders: NN+ 2x (32 768 env steps) vs random actions (the Voronoi strategy is for one evader)."
- file: edge.gif
  task: pszoo/Edge-v0
  policy: leaderboard/swarm/checkpoints/edge_hist_2d.pt
  baseline: random
  seed: 1
  steps: 500
  every: 4
  caption: "Edge-v0, 10 robots (pymunk): swarm TRPO with the 2D-histogram observation, eta = 2 (fig3_4b, 100 000 env steps) vs random actions; orange: the pairs closer than d_c = 0.2 m (each counts as an edge)."
- file: link.gif
  task: pszoo/Link-v0
  policy: leaderboard/swarm/checkpoints/link_sp_2d.pt
  baseline: random
  seed: 1
  steps: 500
  every: 4
  caption: "Link-v0, 10 robots, two red points: swarm TRPO with 2DSP observations (fig3_4c, d_c = 0.24 m, 100 000 env steps) vs random actions; orange: the shortest path of a link between the points. The policy links them in part of its steps (training's sample return 171; a linked step earns at most 1)."
- file: mamujoco_swimmer.gif
  task: pszoo/MaMuJoCo-ManySegmentSwimmer-v0
  policy: leaderboard/swarm/checkpoints/mamujoco_swimmer_set_embedding.pt
  baseline: random
  seed: 1
  steps: 400
  every: 8
  caption: "MaMuJoCo ManySegmentSwimmer, 4 segments (one agent per hinge): swarm TRPO with the neighbourhood set embedding (mamujoco_swimmer_long, 120 000 env steps, seed 3; deterministic return 169) vs random torques; the camera follows the torso, the floor moves."
- file: mamujoco_swimmer_n6.gif
  task: pszoo/MaMuJoCo-ManySegmentSwimmer-v0
  policy: leaderboard/swarm/checkpoints/mamujoco_swimmer_set_embedding.pt
  baseline: random
  n_agents: 6
  seed: 1
  steps: 400
  every: 8
  caption: "MaMuJoCo ManySegmentSwimmer with 6 segments: the same set-embedding policy, trained with 4, vs random torques."
- file: mamujoco_swimmer_n8.gif
  task: pszoo/MaMuJoCo-ManySegmentSwimmer-v0
  policy: leaderboard/swarm/checkpoints/mamujoco_swimmer_set_embedding.pt
  baseline: random
  n_agents: 8
  seed: 1
  steps: 400
  every: 8
  caption: "MaMuJoCo ManySegmentSwimmer with 8 segments: the same set-embedding policy, trained with 4, vs random torques."
- file: mamujoco_halfcheetah.gif
  task: pszoo/MaMuJoCo-HalfCheetah-v0
  policy: leaderboard/swarm/checkpoints/mamujoco_halfcheetah_mlp.pt
  baseline: random
  seed: 1
  steps: 300
  every: 10
  fps: 10
  caption: "MaMuJoCo HalfCheetah 6x1 (one agent per joint): swarm TRPO with the per-agent MLP over MaMuJoCo's padded observation and a one-hot id (mamujoco_halfcheetah_long, 120 000 env steps, seed 0; deterministic return 290, the best of 5 seeds) vs random torques. It runs pitched nose-down (torso up to 53 degrees from level; 16.8 m in 1000 steps from this start), not the upright gait of longer-trained cheetahs; the camera follows the torso."
