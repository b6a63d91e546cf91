"""Rendering of swarm states: off-screen ``rgb_array`` frames (pygame surfaces, no display
needed), a lazily opened ``human`` window, and :func:`render_episode_gif`.

pygame is imported only when a frame is drawn; nothing touches a display at import time. For
``human`` mode on a headless machine set ``SDL_VIDEODRIVER=dummy``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from swarm_envs.core import SwarmTask

FRAME_SIZE = 400
AGENT_COLOR = (40, 90, 200)
EVADER_COLOR = (220, 40, 40)
EDGE_COLOR = (200, 210, 230)
BACKGROUND = (250, 250, 250)
WALL_COLOR = (60, 60, 60)


def _pygame():
    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


def draw_frame(task: SwarmTask, env_index: int = 0, size: int = FRAME_SIZE) -> np.ndarray:
    """RGB image ``(size, size, 3)`` uint8 of env copy ``env_index`` (y axis pointing up)."""
    pygame = _pygame()
    surf = pygame.Surface((size, size))
    surf.fill(BACKGROUND)
    scale = size / task.geom.size

    def px(p: np.ndarray) -> tuple[int, int]:
        return int(round(p[0] * scale)), int(round(size - 1 - p[1] * scale))

    alive = task.alive[env_index]
    pos, theta = task.pos[env_index], task.theta[env_index]
    nb = task.nb
    if task.comm_radius is not None and nb is not None:
        sel = (nb.env == env_index) & (nb.src < nb.dst)
        for i, j in zip(nb.src[sel], nb.dst[sel]):
            if np.all(np.abs(pos[i] - pos[j]) <= task.geom.size / 2):  # skip edges across the torus seam
                pygame.draw.line(surf, EDGE_COLOR, px(pos[i]), px(pos[j]), 1)
    if not task.geom.torus:
        pygame.draw.rect(surf, WALL_COLOR, pygame.Rect(0, 0, size, size), 2)
    radius = max(2, int(round(1.5 * scale)))
    for i in np.flatnonzero(alive):
        c = px(pos[i])
        tip = px(pos[i] + 3.0 * np.array([np.cos(theta[i]), np.sin(theta[i])]))
        pygame.draw.circle(surf, AGENT_COLOR, c, radius)
        pygame.draw.line(surf, AGENT_COLOR, c, tip, 2)
    for e in getattr(task, "evaders", np.zeros((1, 0, 2)))[env_index]:
        pygame.draw.circle(surf, EVADER_COLOR, px(e), radius + 1)
    return np.ascontiguousarray(pygame.surfarray.array3d(surf).transpose(1, 0, 2))


class HumanWindow:
    """A pygame window that shows frames; opened on the first :meth:`show`."""

    def __init__(self, fps: int = 10) -> None:
        self.fps = fps
        self._screen: Any = None
        self._clock: Any = None

    def show(self, frame: np.ndarray) -> None:
        pygame = _pygame()
        if self._screen is None:
            pygame.display.init()
            self._screen = pygame.display.set_mode(frame.shape[1::-1])
            pygame.display.set_caption("policy-search-zoo swarm")
            self._clock = pygame.time.Clock()
        pygame.event.pump()
        self._screen.blit(pygame.surfarray.make_surface(frame.transpose(1, 0, 2)), (0, 0))
        pygame.display.flip()
        self._clock.tick(self.fps)

    def close(self) -> None:
        if self._screen is not None:
            pygame = _pygame()
            pygame.display.quit()
            self._screen = None


def render_episode_gif(
    task_id: str,
    out: str | os.PathLike[str],
    seed: int = 0,
    steps: int | None = None,
    fps: int = 20,
    policy: Callable[[SwarmTask, np.random.Generator], np.ndarray] | None = None,
    size: int = 256,
    **kwargs: Any,
) -> str:
    """Write a GIF of one episode of a registered swarm task; returns the path.

    ``policy(task, rng) -> actions (1, N, 2)``; the default is the consensus controller for
    rendezvous tasks and uniform random actions otherwise. ``steps`` caps the episode length.
    """
    from PIL import Image

    import registry
    from swarm_envs.tasks.rendezvous import Rendezvous

    env = registry.make_vec(task_id, num_envs=1, seed=seed, **kwargs)
    task = env.task
    rng = np.random.default_rng(seed)
    if policy is None:
        if isinstance(task, Rendezvous):
            from algos.baselines.consensus import ConsensusController

            controller = ConsensusController()
            policy = lambda t, r: controller.act(t)  # noqa: ARG005
        else:
            policy = lambda t, r: r.uniform(-1.0, 1.0, t.action_shape)
    env.reset(seed=seed)
    n_steps = task.max_steps if steps is None else int(steps)
    frames = [draw_frame(task, 0, size)]
    for _ in range(n_steps):
        _, _, term, trunc, _ = env.step(policy(task, rng))
        frames.append(draw_frame(task, 0, size))
        if term.any() or trunc.any():  # the episode ended; the next step would autoreset
            break
    images = [Image.fromarray(f) for f in frames]
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / max(fps, 1)), loop=0)
    env.close()
    return str(out)
