"""An example keepaway-bench plugin: registers the ``linear_q`` learner (see examples/plugin/README.md)."""

from __future__ import annotations


def register_algorithms() -> None:
    """Entry point of the group ``keepaway_bench.algorithms``: called once when keepaway-bench's registry loads."""
    from keepaway_bench.algorithms.registry import register

    from .linear_q import LinearQAgent, LinearQConfig

    register("linear_q", LinearQAgent, LinearQConfig, learner=True, independent=True, shared=False,
             config_module="keepaway_plugin_example.configs")  # the package holding algorithm/linear_q.yaml
