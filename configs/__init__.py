"""Hydra configs, installed as keepaway_bench.configs."""
