"""MAPPO / IPPO with torchrl on a swarm task (default: RendezvousGlobal, flat ``concat`` observations).

torchrl's own parts end to end: :class:`swarm_envs.torchrl.SwarmTorchRLEnv` (VMAS layout),
``MultiAgentMLP`` actor (decentralised, shared parameters) and critic (centralised for MAPPO,
per-agent for IPPO), ``Collector``, ``MultiAgentGAE`` (inside ``MAPPOLoss`` / ``IPPOLoss``:
it broadcasts the team-level done flags along the agent dimension) and minibatch epochs::

    python examples/torchrl_mappo.py --iterations 60 --num-envs 8 --horizon 100 --algo mappo

Budget: ``iterations * num_envs * horizon`` env steps (one step of one copy; N agent transitions).
Prints one line per iteration: env steps, the mean undiscounted team return of the episodes that
ended in the batch (the thesis's G_bar), the losses.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import torch
from tensordict.nn import NormalParamExtractor, TensorDictModule
from torch import nn
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, ReplayBuffer
from torchrl.data.replay_buffers.samplers import SamplerWithoutReplacement
from torchrl.modules import MultiAgentMLP, ProbabilisticActor, TanhNormal
from torchrl.objectives.multiagent import IPPOLoss, MAPPOLoss

import registry

TASK = "pszoo/RendezvousGlobal-v0"


def build(env: Any, algo: str, hidden: int, seed: int) -> tuple[ProbabilisticActor, TensorDictModule]:
    """The actor (TanhNormal over the action box) and the critic for ``env``."""
    torch.manual_seed(seed)  # torchrl's modules initialise from torch's global generator
    N = env.n_agents
    obs_dim = env.observation_spec["agents", "observation"].shape[-1]
    act_spec = env.full_action_spec_unbatched["agents", "action"]
    A = act_spec.shape[-1]
    trunk = MultiAgentMLP(
        n_agent_inputs=obs_dim, n_agent_outputs=2 * A, n_agents=N, centralized=False, share_params=True,
        depth=2, num_cells=hidden, activation_class=nn.Tanh,
    )  # fmt: skip
    actor_net = TensorDictModule(
        nn.Sequential(trunk, NormalParamExtractor()),
        in_keys=[("agents", "observation")],
        out_keys=[("agents", "loc"), ("agents", "scale")],
    )
    actor = ProbabilisticActor(
        actor_net,
        in_keys=[("agents", "loc"), ("agents", "scale")],
        out_keys=[("agents", "action")],
        spec=env.full_action_spec_unbatched,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": act_spec.space.low, "high": act_spec.space.high},
        return_log_prob=True,
        log_prob_key=("agents", "sample_log_prob"),
    )
    critic_net = MultiAgentMLP(
        n_agent_inputs=obs_dim, n_agent_outputs=1, n_agents=N, centralized=algo == "mappo", share_params=True,
        depth=2, num_cells=hidden, activation_class=nn.Tanh,
    )  # fmt: skip
    critic = TensorDictModule(critic_net, in_keys=[("agents", "observation")], out_keys=[("agents", "state_value")])
    return actor, critic


def train(
    iterations: int = 60,
    num_envs: int = 8,
    horizon: int = 100,
    algo: str = "mappo",
    seed: int = 0,
    hidden: int = 64,
    epochs: int = 4,
    minibatch: int = 400,
    lr: float = 3e-4,
    log: Callable[[dict[str, float]], None] | None = None,
    **task_kwargs: Any,
) -> list[dict[str, float]]:
    """Train and return one dict per iteration (``steps``, ``team_return`` or NaN, losses)."""
    if algo not in ("mappo", "ippo"):
        raise ValueError(f"algo must be 'mappo' or 'ippo', got {algo!r}")
    kwargs = {"obs_model": "concat", **task_kwargs}
    env = registry.make_torchrl(TASK, num_envs=num_envs, seed=seed, **kwargs)
    actor, critic = build(env, algo, hidden, seed)
    Loss = MAPPOLoss if algo == "mappo" else IPPOLoss
    loss = Loss(actor_network=actor, critic_network=critic, clip_epsilon=0.2, entropy_coeff=0.0)
    loss.set_keys(
        reward=("agents", "reward"),
        action=("agents", "action"),
        sample_log_prob=("agents", "sample_log_prob"),
        value=("agents", "state_value"),
        done="done",
        terminated="terminated",
    )
    loss.make_value_estimator(gamma=0.99, lmbda=0.95)
    optim = torch.optim.Adam(loss.parameters(), lr=lr)
    frames = num_envs * horizon
    collector = Collector(
        env,
        actor,
        frames_per_batch=frames,
        total_frames=frames * iterations,
        device="cpu",
        auto_register_policy_transforms=False,  # a feed-forward policy needs no InitTracker
    )
    minibatch = min(minibatch, frames)
    buffer = ReplayBuffer(storage=LazyTensorStorage(frames), sampler=SamplerWithoutReplacement(), batch_size=minibatch)
    episode_return = torch.zeros(num_envs)
    out: list[dict[str, float]] = []
    for it, batch in enumerate(collector):
        # team return of the episodes that ended in this batch (team reward = mean over alive agents)
        rew = batch["next", "agents", "reward"].squeeze(-1)
        alive = batch["next", "agents", "alive"].squeeze(-1).float()
        team = (rew * alive).sum(-1) / alive.sum(-1).clamp_min(1.0)  # (E, T)
        done = batch["next", "done"].squeeze(-1)
        ended = []
        for t in range(team.shape[1]):
            episode_return += team[:, t]
            ended += episode_return[done[:, t]].tolist()
            episode_return[done[:, t]] = 0.0
        with torch.no_grad():
            loss.value_estimator(
                batch, params=loss.critic_network_params, target_params=loss.target_critic_network_params
            )
        buffer.extend(batch.reshape(-1))
        stats: dict[str, float] = {}
        for _ in range(epochs):
            for _ in range(frames // minibatch):
                terms = loss(buffer.sample())
                total = terms["loss_objective"] + terms["loss_critic"] + terms.get("loss_entropy", 0.0)
                optim.zero_grad()
                total.backward()
                nn.utils.clip_grad_norm_(loss.parameters(), 1.0)
                optim.step()
                stats = {k: float(v.detach()) for k, v in terms.items() if k.startswith("loss_")}
        collector.update_policy_weights_()
        row = {"iteration": it, "steps": float((it + 1) * frames), **stats}
        row["team_return"] = float(torch.tensor(ended).mean()) if ended else float("nan")
        out.append(row)
        if log is not None:
            log(row)
    collector.shutdown()
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--iterations", type=int, default=60)
    p.add_argument("--num-envs", type=int, default=8)
    p.add_argument("--horizon", type=int, default=100, help="steps per copy per iteration (= the episode length)")
    p.add_argument("--algo", choices=("mappo", "ippo"), default="mappo")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-agents", type=int, default=20)
    a = p.parse_args(argv)
    torch.set_num_threads(1)
    train(
        a.iterations, a.num_envs, a.horizon, a.algo, a.seed, n_agents=a.n_agents, max_steps=a.horizon,
        log=lambda r: print(
            f"it {r['iteration']:3d}  steps {int(r['steps']):7d}  G_bar {r['team_return']:9.3f}  "
            f"actor {r.get('loss_objective', float('nan')):+.4f}  critic {r.get('loss_critic', float('nan')):.4f}",
            flush=True,
        ),
    )  # fmt: skip


if __name__ == "__main__":
    main()
