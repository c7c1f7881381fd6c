"""keepaway-bench: the RoboCup keepaway task of Stone, Sutton & Kuhlmann (2005) as a fast benchmark."""

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .task import ConfigError, TaskSpec  # noqa: E402

__version__ = "0.1.0"
__all__ = ["ConfigError", "TaskSpec", "__version__"]


def __getattr__(name: str):
    """``keepaway_bench.aec_env(...)`` / ``keepaway_bench.parallel_env(...)`` (DESIGN.md §1), imported on
    first use so that the simulator alone does not load gymnasium and PettingZoo."""
    if name in ("aec_env", "parallel_env"):
        from . import envs

        return getattr(envs, name)
    raise AttributeError(f"module 'keepaway_bench' has no attribute {name!r}")
