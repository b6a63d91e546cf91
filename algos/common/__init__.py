"""What the optimizers and learners share: Gaussian helpers (:mod:`.gaussian`), rank-based fitness
shaping (:mod:`.ranking`) and argument checks (:mod:`.checks`)."""
