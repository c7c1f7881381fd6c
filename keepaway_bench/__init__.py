"""keepaway-bench: the RoboCup keepaway task of Stone, Sutton & Kuhlmann (2005) as a fast benchmark."""

from .task import ConfigError, TaskSpec

__version__ = "0.1.0"
__all__ = ["ConfigError", "TaskSpec", "__version__"]
