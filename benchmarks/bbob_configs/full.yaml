# Thesis protocol (5.5.1.1, Fig. 5.5, B.2-B.4): 24 functions, 2..40-D, 15 instances, budget 10 000 n,
# final target 1e-8, restarts with a larger population on failure (IPOP). Hours to days of CPU time:
# run a subset with --functions/--dimensions/--algos.
algorithms:
  - cas_more
  - more
  - cma_es
  - xnes
  - pycma
  - pycma_bipop
functions: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 24]
dimensions: [2, 3, 5, 10, 20, 40]
instances: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15]
budget_multiplier: 10000
target: 1.0e-8
restarts: ipop
sigma0: 2.0
seed: 0
postprocess: true
skip_unavailable: true
