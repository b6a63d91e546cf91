"""Episodic movement-primitive tasks (Gymnasium).

This package does not register anything: the ``pszoo/*`` ids are registered by the project's one
wiring point, ``registry``. Use ``import registry`` first, or name it in the id, which Gymnasium
imports for you: ``gymnasium.make("registry:pszoo/HoleReacherProMP-v0")``.
"""
