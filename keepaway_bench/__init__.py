"""keepaway-bench: the RoboCup keepaway task of Stone, Sutton & Kuhlmann (2005) as a fast benchmark.

Importing the package registers the gymnasium ids of the standard tasks (spec §3.1), as gymnasium's
third-party environments do on import of their package, one per task and version of the dynamics
(``ENV_IDS``; the version history is in the docstring of keepaway_bench.envs.gym_env.KeepawayEnv):

    keepaway_bench/Keepaway-3v2-v0   3v2 on 20x20, v0: the pre-validation dynamics (profile classic, version 0)
    keepaway_bench/Keepaway-4v3-v0   4v3 on 30x30, v0
    keepaway_bench/Keepaway-5v4-v0   5v4 on 35x35, v0
    keepaway_bench/Keepaway-3v2-v1   3v2 on 20x20, v1: the real server's mechanisms (profile modern, version 1)
    keepaway_bench/Keepaway-4v3-v1   4v3 on 30x30, v1
    keepaway_bench/Keepaway-5v4-v1   5v4 on 35x35, v1

The entry points are strings, so the env modules (and PettingZoo) load only when ``gymnasium.make`` or
``gymnasium.make_vec`` builds an env. Where gymnasium is not imported yet, the ids are registered the
moment it is, so that the simulator alone (``keepaway_bench.sim``) loads no gymnasium.
"""

import importlib.abc
import importlib.util
import sys

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .task import ENV_IDS, ENV_VERSIONS, STANDARD_TASKS, ConfigError, TaskSpec  # noqa: E402

__version__ = "0.2.0"
__all__ = ["ConfigError", "ENV_IDS", "ENV_VERSIONS", "STANDARD_TASKS", "TaskSpec", "__version__"]

def _register_envs() -> None:
    """gymnasium ids with string entry points (gymnasium's ``register``; ``make`` imports the module);
    the vector entry point makes ``make_vec`` build the batched env (keepaway_bench.envs.vector_env)."""
    import gymnasium

    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(env_id, entry_point="keepaway_bench.envs.gym_env:KeepawayEnv", kwargs=dict(kwargs),
                               vector_entry_point="keepaway_bench.envs.vector_env:make_vector_env")


class _RegisterOnGymnasiumImport(importlib.abc.MetaPathFinder):
    """Finds gymnasium once, for the import system, and registers the ids right after its module runs."""

    def find_spec(self, fullname, path=None, target=None):  # noqa: ANN001, ANN201 (importlib's signature)
        if fullname != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(fullname)
        if spec is not None and spec.loader is not None:
            run_module = spec.loader.exec_module

            def run_and_register(module) -> None:  # noqa: ANN001
                run_module(module)
                _register_envs()

            spec.loader.exec_module = run_and_register  # type: ignore[method-assign]
        return spec


if "gymnasium" in sys.modules:
    _register_envs()
else:
    sys.meta_path.insert(0, _RegisterOnGymnasiumImport())


def __getattr__(name: str):
    """``keepaway_bench.aec_env(...)`` / ``keepaway_bench.parallel_env(...)`` (docs/python.md), imported on
    first use so that the simulator alone does not load the env modules and PettingZoo."""
    if name in ("aec_env", "parallel_env"):
        from . import envs

        return getattr(envs, name)
    raise AttributeError(f"module 'keepaway_bench' has no attribute {name!r}")
