"""Scripted (non-learning) baseline controllers."""

from algos.baselines.consensus import ConsensusController

__all__ = ["ConsensusController"]
