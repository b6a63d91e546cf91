"""Speed of the swarm evaluation protocols (issue 10: 1000 episodes x 1024 steps of global
rendezvous at N = 100 with the NN+ policy in <= 3 min on the 2-core machine). Not a timed test.

Measures, in the same run and on the same batch of ``E`` copies, all with the NN+ observations
(set / extended): the raw batched env (zero actions through the task core), the distance protocol
with zero actions and with the consensus controller, and the
distance protocol with the committed NN+ checkpoint (``pszoo swarm-eval``'s own code path,
:func:`benchmarks.swarm_eval.run_policy`); prints env-steps/s, each ratio to the raw env, and the
time 1000 x 1024 env steps would take at that rate. Run::

    python -m benchmarks.perf.swarm_eval_bench [--copies 100] [--steps 30] [--n-agents 100]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

import registry
from benchmarks.swarm_controllers import Controller, make_controller
from benchmarks.swarm_eval import parse_config, run_policy

CHECKPOINT = "leaderboard/swarm/checkpoints/rendezvous_global_nn_plus.pt"
GOAL_STEPS = 1000 * 1024  # env steps of the goal
GOAL_SECONDS = 180.0


class ZeroActions(Controller):
    kind = "zeros"

    def act(self, task, obs):  # noqa: ANN001, ANN201
        return np.zeros(task.action_shape)


def raw_rate(n_agents: int, copies: int, steps: int) -> float:
    """Env-steps/s of the batched core stepped with zero actions (observations built, no metric)."""
    env = registry.make_vec("pszoo/RendezvousGlobal-v0", num_envs=copies, n_agents=n_agents,
                            obs_model="set", feature_set="extended")  # fmt: skip
    env.reset(seed=0)
    a = np.zeros(env.task.action_shape)
    t0 = time.perf_counter()
    for _ in range(steps):
        env.task.step(a)
    return copies * steps / (time.perf_counter() - t0)


def protocol_rate(controller: Controller, n_agents: int, copies: int, steps: int) -> float:
    cfg = parse_config({"name": "bench", "protocol": "distance", "episodes": copies, "batch": copies, "steps": steps,
                        "policies": {controller.name: "random"},
                        "settings": {"s": {"task": "pszoo/RendezvousGlobal-v0",
                                           "kwargs": {"n_agents": n_agents}}}})  # fmt: skip
    r = run_policy(cfg, cfg.settings[0], controller)
    return r.env_steps / r.wall_time


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--copies", type=int, default=100)
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--n-agents", type=int, default=100)
    p.add_argument("--checkpoint", default=CHECKPOINT)
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds; the median rate is reported")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    n, E, T = args.n_agents, args.copies, args.steps
    obs = {"obs_model": "set", "feature_set": "extended"}  # NN+ observations for every case (same env cost)
    zeros = ZeroActions("zeros")
    zeros.obs_kwargs = dict(obs)
    consensus = make_controller("consensus")
    consensus.obs_kwargs = dict(obs)
    cases = {
        "raw env (zero actions, no metric)": lambda: raw_rate(n, E, T),
        "protocol, zero actions": lambda: protocol_rate(zeros, n, E, T),
        "protocol, consensus": lambda: protocol_rate(consensus, n, E, T),
        "protocol, NN+ checkpoint": lambda: protocol_rate(make_controller(args.checkpoint, name="nn_plus"), n, E, T),
    }
    rates: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.rounds):  # interleaved, so that load changes hit every case alike
        for k, f in cases.items():
            rates[k].append(f())
    rows = [(k, float(np.median(v))) for k, v in rates.items()]
    base = rows[0][1]
    print(f"RendezvousGlobal-v0, N = {n}, {E} copies, {T} steps per measurement, median of {args.rounds} rounds")
    print(f"{'case':<36} {'env-steps/s':>12} {'vs raw env':>10} {'1000 x 1024 steps':>18}")
    for name, rate in rows:
        print(f"{name:<36} {rate:12.0f} {rate / base:10.2f} {GOAL_STEPS / rate / 60:15.1f} min")
    print(f"goal: {GOAL_STEPS / GOAL_SECONDS:.0f} env-steps/s (1000 x 1024 in {GOAL_SECONDS / 60:.0f} min)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
