"""The leaderboard: results store → rliable statistics → matplotlib plots → Markdown + HTML.

Modules: :mod:`~benchmarks.report.stats` (IQM and stratified bootstrap CIs through rliable),
:mod:`~benchmarks.report.data` (groups of runs from the store, curves on a common grid),
:mod:`~benchmarks.report.ecdf` (BBOB runtime ECDFs from the BBOB track's summary CSV),
:mod:`~benchmarks.report.plots` (figures), :mod:`~benchmarks.report.render` (pages),
:mod:`~benchmarks.report.cli` (``pszoo leaderboard``).
"""
