"""keepaway-bench: the RoboCup keepaway task of Stone, Sutton & Kuhlmann (2005) as a fast benchmark.

Importing the package registers the gymnasium ids of the standard tasks (spec §3.1), as gymnasium's
third-party environments do on import of their package:

    keepaway_bench/Keepaway-3v2-v0   3v2 on 20x20
    keepaway_bench/Keepaway-4v3-v0   4v3 on 30x30
    keepaway_bench/Keepaway-5v4-v0   5v4 on 35x35

The entry points are strings, so the env modules (and PettingZoo) load only when ``gymnasium.make`` or
``gymnasium.make_vec`` builds an env.
"""

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .task import ConfigError, TaskSpec  # noqa: E402

__version__ = "0.1.0"
__all__ = ["ConfigError", "STANDARD_TASKS", "TaskSpec", "__version__"]

STANDARD_TASKS = {"3v2": (3, 2, 20.0), "4v3": (4, 3, 30.0), "5v4": (5, 4, 35.0)}
"""The standard tasks of spec §3.1: name -> (keepers, takers, side of the square region in m)."""


def _register_envs() -> None:
    """gymnasium ids with string entry points (gymnasium's ``register``; ``make`` imports the module);
    the vector entry point makes ``make_vec`` build the batched env (keepaway_bench.envs.vector_env)."""
    import gymnasium

    for name, (n, m, size) in STANDARD_TASKS.items():
        env_id = f"keepaway_bench/Keepaway-{name}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="keepaway_bench.envs.gym_env:KeepawayEnv",
                               kwargs={"keepers": n, "takers": m, "length": size, "width": size},
                               vector_entry_point="keepaway_bench.envs.vector_env:make_vector_env")


_register_envs()


def __getattr__(name: str):
    """``keepaway_bench.aec_env(...)`` / ``keepaway_bench.parallel_env(...)`` (DESIGN.md §1), imported on
    first use so that the simulator alone does not load the env modules and PettingZoo."""
    if name in ("aec_env", "parallel_env"):
        from . import envs

        return getattr(envs, name)
    raise AttributeError(f"module 'keepaway_bench' has no attribute {name!r}")
