"""Throughput benchmarks of the envs and optimizers (not timed tests)."""
