"""Episodic movement-primitive tasks (Gymnasium); importing registers every id."""

import registry  # noqa: F401  (registers the pszoo/* ids with Gymnasium)
