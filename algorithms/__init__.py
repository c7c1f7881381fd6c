"""Learners and benchmark policies, installed as ``keepaway_bench.algorithms`` (DESIGN.md §2)."""
