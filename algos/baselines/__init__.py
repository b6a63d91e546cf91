"""Scripted (non-learning) baseline controllers: ``act(task) -> actions (E, N, 2)``."""

from algos.baselines.consensus import ConsensusController
from algos.baselines.unicycle import PDGains, velocity_to_actions
from algos.baselines.voronoi import VoronoiPursuit

__all__ = ["ConsensusController", "PDGains", "VoronoiPursuit", "velocity_to_actions"]
