"""The benchmark runner: YAML configs → grid of trials → executors → SQLite results store.

Modules: :mod:`~benchmarks.runner.config` (validation), :mod:`~benchmarks.runner.grid` (expansion,
hashes), :mod:`~benchmarks.runner.tasks` (episodic and BBOB tasks), :mod:`~benchmarks.runner.protocols`
(black-box and step-based trial loops), :mod:`~benchmarks.runner.trial` (one trial in a worker),
:mod:`~benchmarks.runner.executors` (``local`` process pool, ``ray``), :mod:`~benchmarks.runner.store`
(SQLite), :mod:`~benchmarks.runner.runner` (the grid loop with progress), :mod:`~benchmarks.runner.cli`.
"""
