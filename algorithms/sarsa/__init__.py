"""Tile-coding SMDP Sarsa(lambda), the reference learner (spec §12)."""

from .agent import SarsaAgent, SarsaConfig  # noqa: F401  (the registry names them: registry.BUILTINS)
