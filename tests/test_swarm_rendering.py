"""Rendering: off-screen frames, headless human mode, GIF helper and ``pszoo render``."""

from __future__ import annotations

import os

import numpy as np
from PIL import Image

import registry
from benchmarks.cli import main as cli_main
from benchmarks.swarm_render import render_episode_gif
from swarm_envs.rendering import draw_frame

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")


def test_rgb_array_frames_show_agents_and_evaders():
    p = registry.make("pszoo/PursuitLocal-v0", render_mode="rgb_array", seed=0)
    p.reset()
    frame = p.render()
    assert frame.shape == (400, 400, 3) and frame.dtype == np.uint8
    red = (frame[..., 0] > 180) & (frame[..., 1] < 80)
    blue = (frame[..., 2] > 150) & (frame[..., 0] < 80)
    assert red.any() and blue.any()
    p.step({a: np.array([1.0, 0.0]) for a in p.agents})
    assert not np.array_equal(frame, p.render())  # agents moved
    small = draw_frame(p.task, 0, size=64)
    assert small.shape == (64, 64, 3)


def test_human_mode_is_headless_safe():
    p = registry.make("pszoo/RendezvousGlobal-v0", render_mode="human", seed=0)
    p.reset()
    assert p.render() is None
    p.close()


def test_gif_helper_and_cli(tmp_path):
    out = tmp_path / "ep.gif"
    render_episode_gif("pszoo/RendezvousGlobal-v0", out, seed=0, steps=6, fps=10)
    with Image.open(out) as im:
        assert im.n_frames == 7
    out2 = tmp_path / "cli.gif"
    assert cli_main(["render", "pszoo/PursuitGlobal-v0", "--out", str(out2), "--steps", "4"]) == 0
    with Image.open(out2) as im:
        assert im.n_frames >= 2
