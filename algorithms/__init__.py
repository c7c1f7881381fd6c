"""Learners and benchmark policies, installed as ``keepaway_bench.algorithms`` (docs/layout.md)."""
