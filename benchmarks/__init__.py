"""Benchmark runner, BBOB track, performance benchmarks and the leaderboard renderer."""
