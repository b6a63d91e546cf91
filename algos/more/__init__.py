"""The MORE family of stochastic-search optimizers (thesis chapters 5 and 6), built from shared parts.

Parts: :mod:`.gaussian` (search distribution, KL), :mod:`.buffer` (FIFO samples),
:mod:`.normalization` (whitening, target normalisation), :mod:`.surrogate` (quadratic least squares),
:mod:`.duals` (mean, covariance and joint duals), :mod:`.stepsize` (evolution path),
:mod:`.params` (hyper-parameters, Table B.1) and :mod:`.variants` (the optimizers).
"""

from .variants import CAMORE, CASMORE, MORE, MORELS, FactorizedMORE

__all__ = ["CAMORE", "CASMORE", "MORE", "MORELS", "FactorizedMORE"]
