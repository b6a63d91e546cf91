# BBOB smoke run for CI (< 1 min): a few functions, 2-D and 5-D, 2 instances, a small budget.
# Zoo optimizers that are not registered/importable yet are skipped with a message.
algorithms:
  - cma_es
  - xnes
  - cas_more
  - pycma          # reference: pycma's fmin2 with IPOP restarts
  - pycma_bipop    # reference: pycma's fmin2 with BIPOP restarts
functions: [1, 8, 10, 15]   # sphere, Rosenbrock, ellipsoid, Rastrigin
dimensions: [2, 5]
instances: [1, 2]
budget_multiplier: 200
target: 1.0e-8
restarts: ipop
sigma0: 2.0
seed: 0
postprocess: false
skip_unavailable: true
