"""Swarm tasks: small subclasses of :class:`swarm_envs.core.SwarmTask` (thesis 4.4.2-4.4.4)."""
