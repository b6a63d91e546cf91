"""Episodic tasks: each module defines a ProMP black-box env and its step-based twin."""
