"""Hydra configs of the plugin: algorithm/linear_q.yaml (keepaway-bench adds this package to the search path)."""
