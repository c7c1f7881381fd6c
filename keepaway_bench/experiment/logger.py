"""Live training curves: ``train logger=tensorboard`` writes scalars into ``<run>/tensorboard/`` as the run
goes (docs/training.md "Live curves"); ``logger=none`` (the default) writes nothing.

Tags, with the step they are logged at:

* ``episode/duration_s``, ``episode/window_mean_s`` (the mean of the last 1000 episodes, §14.2),
  ``time/sim_hours``: every episode, step = the episode's number;
* ``time/cycles_per_s``: every 50 episodes, step = the episode's number;
* ``eval/mean_s``: every frozen evaluation (its mean episode duration), step = the episodes trained so far;
* the framework learners' own training scalars (``train/...``): step = the decisions so far (SB3 writes
  its own logger's scalars into the same folder, at its ``num_timesteps``).

The event files are TensorBoard's own format, written with the tensorboard package (no torch needed):
``tensorboard --logdir <run>/tensorboard``.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

from ..task import ConfigError

LOGGERS = ("none", "tensorboard")
FOLDER = "tensorboard"  # inside the run folder


def check_logger(kind: object) -> None:
    """A known logger whose package is installed; else ConfigError naming ``logger``."""
    if kind not in LOGGERS:
        raise ConfigError(f"logger: {kind!r} is unknown; allowed: {', '.join(LOGGERS)}")
    if kind == "tensorboard" and importlib.util.find_spec("tensorboard") is None:
        raise ConfigError("logger: 'tensorboard' needs the tensorboard package (pip install tensorboard; "
                          "it is in the rl extra)")


class ScalarLogger:
    """logger=none: every scalar is dropped."""

    active = False

    def scalar(self, tag: str, value: float, step: int) -> None:
        pass

    def close(self) -> None:
        pass


class TensorBoardLogger(ScalarLogger):
    """Scalars as TensorBoard events in ``folder`` (a new event file per session of a resumed run)."""

    active = True

    def __init__(self, folder: Path) -> None:
        from tensorboard.compat.proto.event_pb2 import Event
        from tensorboard.compat.proto.summary_pb2 import Summary
        from tensorboard.summary.writer.event_file_writer import EventFileWriter

        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self._event, self._summary = Event, Summary
        self._writer = EventFileWriter(str(folder))

    def scalar(self, tag: str, value: float, step: int) -> None:
        summary = self._summary(value=[self._summary.Value(tag=tag, simple_value=float(value))])
        self._writer.add_event(self._event(wall_time=time.time(), step=int(step), summary=summary))

    def close(self) -> None:
        self._writer.close()


def make_logger(kind: str, out: Path) -> ScalarLogger:
    """The logger of a train run writing into ``out`` (check_logger has passed)."""
    return TensorBoardLogger(out / FOLDER) if kind == "tensorboard" else ScalarLogger()
