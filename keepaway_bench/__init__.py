"""keepaway-bench: the RoboCup keepaway task of Stone, Sutton & Kuhlmann (2005) as a fast benchmark."""

from ._numba_cache import configure as _configure_numba_cache

_configure_numba_cache()

from .task import ConfigError, TaskSpec  # noqa: E402

__version__ = "0.1.0"
__all__ = ["ConfigError", "TaskSpec", "__version__"]
