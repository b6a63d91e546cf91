"""The leaderboard: results store → rliable statistics → matplotlib plots → Markdown + HTML.

Modules: :mod:`~benchmarks.leaderboard.stats` (IQM and stratified bootstrap CIs through rliable),
:mod:`~benchmarks.leaderboard.data` (groups of runs from the store, curves on a common grid),
:mod:`~benchmarks.leaderboard.ecdf` (BBOB runtime ECDFs from the BBOB track's summary CSV),
:mod:`~benchmarks.leaderboard.plots` (figures), :mod:`~benchmarks.leaderboard.render` (pages),
:mod:`~benchmarks.leaderboard.cli` (``pszoo leaderboard``).
"""
