"""Black-box optimizers (ask/tell) and step-based learners."""
