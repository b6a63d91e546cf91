"""Batched swarm environments (PettingZoo parallel + batched numpy core)."""
