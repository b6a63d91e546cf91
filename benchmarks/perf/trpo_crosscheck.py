"""Cross-check (issue 9 item 5): our swarm TRPO vs sb3-contrib's TRPO with the same policy, same budget.

Both learn RendezvousGlobal (N = 20, NN+ = ``set`` observation with ``feature_set="extended"``,
mean embedding) for the same number of env steps with the same batch per iteration:
``algos.trpo.TRPO(num_envs=E, horizon=T)`` on the batched env, and sb3-contrib's ``TRPO`` built by
``algos.sb3.make_sb3_trpo`` (the same ``SetEmbedding`` extractor, separate critic, one 64 ReLU layer,
the thesis's settings where sb3-contrib has them; see its docstring for what differs) on the SB3
façade with ``E`` copies and ``n_steps = T``. Reported per learner and seed:

* ``G_bar`` (train): the thesis's average return — mean undiscounted return of the episodes finished
  during training (team reward = mean over the agents per step, stochastic policy), over the last
  ``--window`` iterations (default: the last quarter of the run);
* ``G_bar`` (eval): the final policy's mean, run deterministically for one episode on ``--eval-envs``
  fresh copies (seeds ``10_000 + seed + i``; the same episodes for both learners);
* ``G_bar`` of the first iteration that finished episodes (the barely trained policy) for scale, and
  the wall time.

Both run torch on one thread. Budget note: sb3-contrib's TRPO costs about 1 ms CPU per agent
transition on the 2-core reference machine (its Fisher-vector products run on the whole batch of
all agents), so at the default budget one seed took 12-14 minutes there (ours 1-5 minutes). Run::

    python -m benchmarks.perf.trpo_crosscheck                              # seeds 0 1, 8 x (10 x 512) env steps
    python -m benchmarks.perf.trpo_crosscheck --seeds 0 --iterations 2 --num-envs 2 --horizon 64   # smoke
    python -m benchmarks.perf.trpo_crosscheck --json results/trpo_crosscheck.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from benchmarks.perf import one_blas_thread

if __name__ == "__main__":  # before numpy is imported
    one_blas_thread()

import numpy as np

import registry

TASK = "pszoo/RendezvousGlobal-v0"
FEATURES = dict(feature_set="extended")


def evaluate(act, seed: int, num_envs: int) -> float:
    """Mean undiscounted team return of one deterministic episode on each of ``num_envs`` copies.

    ``act(obs (E, N, ...)) -> actions (E, N, A)``; copy ``i`` is reset with seed ``10_000 + seed + i``."""
    env = registry.make_vec(TASK, num_envs=num_envs, **FEATURES)
    obs, _ = env.reset(seed=10_000 + seed)
    ret, done = np.zeros(num_envs), np.zeros(num_envs, dtype=bool)
    while not done.all():
        obs, rew, term, trunc, info = env.step(act(obs))
        alive = info["alive"]
        r_team = (rew * alive).sum(axis=1) / np.maximum(alive.sum(axis=1), 1)
        ret += np.where(done, 0.0, r_team)
        done |= term[:, 0] | trunc[:, 0]
    env.close()
    return float(ret.mean())


def _summary(per_iter: list[list[float]], window: int) -> dict[str, Any]:
    tail = [r for rs in per_iter[-window:] for r in rs]
    first = next((rs for rs in per_iter if rs), [])
    return {
        "G_train": float(np.mean(tail)) if tail else float("nan"),
        "G_train_episodes": len(tail),
        "G_first": float(np.mean(first)) if first else float("nan"),
        "curve": [float(np.mean(rs)) if rs else None for rs in per_iter],
    }


def run_ours(seed: int, E: int, T: int, iterations: int, window: int, eval_envs: int) -> dict[str, Any]:
    env = registry.make_vec(TASK, num_envs=E, **FEATURES)
    learner = registry.make_learner("trpo", seed=seed, policy="nn_mean", num_envs=E, horizon=T)
    per_iter: list[list[float]] = []
    t0 = time.perf_counter()
    learner.learn(env, iterations * E * T, lambda info: per_iter.append(list(info["episode_returns"])))
    wall = time.perf_counter() - t0
    out = _summary(per_iter, window)
    out.update(
        learner="algos.trpo",
        seed=seed,
        env_steps=learner.env_steps,
        wall_s=wall,
        G_eval=evaluate(lambda o: learner.act(o, deterministic=True), seed, eval_envs),
    )
    return out


def run_sb3(seed: int, E: int, T: int, iterations: int, window: int, eval_envs: int) -> dict[str, Any]:
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    from algos.sb3 import make_sb3_trpo

    venv = registry.make_sb3_vec(TASK, num_envs=E, seed=seed, **FEATURES)
    N = venv.task.n_agents
    model = make_sb3_trpo(venv, horizon=T, seed=seed)

    class TeamReturns(BaseCallback):
        """The façade's per-agent rewards -> team return per copy (before SB3's bootstrap)."""

        def __init__(self) -> None:
            super().__init__()
            self.ret = np.zeros(E)
            self.per_iter: list[list[float]] = []

        def _on_rollout_start(self) -> None:
            self.per_iter.append([])

        def _on_step(self) -> bool:
            self.ret += self.locals["rewards"].reshape(E, N).mean(axis=1)
            done = self.locals["dones"].reshape(E, N)[:, 0]
            for e in np.flatnonzero(done):
                self.per_iter[-1].append(float(self.ret[e]))
            self.ret[done] = 0.0
            return True

    team_returns = TeamReturns()
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        t0 = time.perf_counter()
        model.learn(iterations * E * T * N, callback=team_returns)
        wall = time.perf_counter() - t0

        def act(obs: dict) -> np.ndarray:
            flat = {k: v.reshape(eval_envs * N, *v.shape[2:]) for k, v in obs.items()}
            a, _ = model.predict(flat, deterministic=True)
            return a.reshape(eval_envs, N, -1)

        g_eval = evaluate(act, seed, eval_envs)
    finally:
        torch.set_num_threads(old)
    out = _summary(team_returns.per_iter, window)
    out.update(learner="sb3-contrib TRPO", seed=seed, env_steps=model.num_timesteps // N, wall_s=wall, G_eval=g_eval)
    return out


def format_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| learner | seed | env steps | G_bar first episodes | G_bar train (last iterations, episodes) "
        "| G_bar eval (deterministic) | wall s |",
        "|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['learner']} | {r['seed']} | {r['env_steps']:,} | {r['G_first']:.1f} | {r['G_train']:.1f} "
            f"({r['G_train_episodes']}) | {r['G_eval']:.1f} | {r['wall_s']:.0f} |"
        )
    for name in dict.fromkeys(r["learner"] for r in rows):
        mine = [r for r in rows if r["learner"] == name]
        tr, ev = np.array([r["G_train"] for r in mine]), np.array([r["G_eval"] for r in mine])
        lines.append(
            f"| **{name}, mean ± sd** | {len(mine)} seeds | | | {tr.mean():.1f} ± {tr.std():.1f} "
            f"| {ev.mean():.1f} ± {ev.std():.1f} | |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    p.add_argument("--num-envs", type=int, default=10, help="env copies (the thesis's workers); default 10")
    p.add_argument("--horizon", type=int, default=512, help="steps per copy per iteration; default 512")
    p.add_argument("--iterations", type=int, default=8, help="iterations = budget / (num_envs * horizon); default 8")
    p.add_argument("--window", type=int, default=None, help="iterations averaged for G_bar train (default: last 1/4)")
    p.add_argument("--eval-envs", type=int, default=10, help="deterministic evaluation episodes; default 10")
    p.add_argument("--learners", default="ours,sb3", help="comma list of ours, sb3")
    p.add_argument("--json", type=Path, default=None, help="also write the rows (with learning curves) here")
    args = p.parse_args(argv)
    window = args.window or max(1, args.iterations // 4)
    E, T = args.num_envs, args.horizon
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"# RendezvousGlobal N=20 NN+ (set, extended), {args.iterations} iterations x {E} x {T} = "
        f"{args.iterations * E * T:,} env steps per run; {os.cpu_count()} CPUs, load {load:.1f}",
        flush=True,
    )
    rows = []
    runners = {"ours": run_ours, "sb3": run_sb3}
    for seed in args.seeds:
        for name in args.learners.split(","):
            row = runners[name.strip()](seed, E, T, args.iterations, window, args.eval_envs)
            rows.append(row)
            print(
                f"# {row['learner']} seed {seed}: G_train {row['G_train']:.1f}, G_eval {row['G_eval']:.1f}, "
                f"{row['wall_s']:.0f} s",
                flush=True,
            )
            if args.json is not None:
                args.json.parent.mkdir(parents=True, exist_ok=True)
                args.json.write_text(json.dumps(rows, indent=1))
    print(format_table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
