"""Episode records: the keepaway-0.6 `.kwy` log (spec §14.1) and the episodes table (docs/training.md)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import numpy as np
import pandas as pd

from ..atomic import write_atomic
from ..stats import mean_ci, normal_mean_ci
from ..task import CYCLES_PER_HOUR, CYCLES_PER_SECOND, TaskSpec, _fmt_len

KWY_FIELDS = (
    "#\n"
    "# Description of Fields:\n"
    "# 1) Episode number\n"
    "# 2) Start time in simulator steps (100ms)\n"
    "# 3) End time in simulator steps (100ms)\n"
    "# 4) Duration in simulator steps (100ms)\n"
    "# 5) (o)ut of bounds / (t)aken away\n"
    "#\n"
)
EPISODE_COLUMNS = ["episode", "start", "end", "duration", "reason", "sim_hours", "wall_s"]
# an evaluation's episodes table: each row's field (0-based) and its episode number on that field first
EVAL_EPISODE_COLUMNS = ["field", "field_episode", *EPISODE_COLUMNS]


def kwy_header(task: TaskSpec) -> str:
    """The header rcssserver writes, byte for byte (two spaces after 'Takers:' and 'Region:')."""
    return (
        f"# Keepers: {task.keepers}\n"
        f"# Takers:  {task.takers}\n"
        f"# Region:  {_fmt_len(task.length)} x {_fmt_len(task.width)}\n" + KWY_FIELDS
    )


class KwyWriter:
    """Appends episode lines to a `.kwy` file, flushed after every episode (§14.1, A.6)."""

    def __init__(self, path: Path, task: TaskSpec, keep_episodes: int | None = None) -> None:
        """A new file; or, with ``keep_episodes``, the existing one cut back to its first episodes
        (a resumed run continues from its checkpoint)."""
        if keep_episodes is None:
            self._f: IO[str] = open(path, "w", encoding="ascii", newline="\n")
            self._f.write(kwy_header(task))
        else:
            lines = Path(path).read_text(encoding="ascii").splitlines(keepends=True)
            header = kwy_header(task)
            n_header = header.count("\n")
            if "".join(lines[:n_header]) != header or len(lines) < n_header + keep_episodes:
                raise ValueError(f"{path}: not the .kwy log of this task with {keep_episodes} episodes")
            kept = "".join(lines[:n_header + keep_episodes])
            write_atomic(path, lambda tmp: tmp.write_text(kept, encoding="ascii"))
            self._f = open(path, "a", encoding="ascii", newline="\n")
        self._f.flush()

    def write(self, number: int, start: int, end: int, reason: str) -> None:
        self._f.write(f"{number}\t{start}\t{end}\t{end - start}\t{reason}\n")
        self._f.flush()

    def close(self) -> None:
        self._f.close()


@dataclass
class KwyLog:
    """A parsed `.kwy` file."""

    keepers: int
    takers: int
    region: tuple[float, float]
    episodes: pd.DataFrame  # columns episode, start, end, duration, reason


def read_kwy(path: str | os.PathLike) -> KwyLog:
    """Parse a `.kwy` log; a malformed line raises ValueError naming the file and line."""
    keepers = takers = 0
    region = (0.0, 0.0)
    rows = []
    with open(path, encoding="ascii") as f:
        for i, line in enumerate(f, 1):
            if line.startswith("#"):
                body = line[1:].strip()
                if body.startswith("Keepers:"):
                    keepers = int(body.split(":")[1])
                elif body.startswith("Takers:"):
                    takers = int(body.split(":")[1])
                elif body.startswith("Region:"):
                    a, b = body.split(":")[1].split("x")
                    region = (float(a), float(b))
                continue
            if not line.strip():
                continue
            parts = line.split()
            if len(parts) != 5 or parts[4] not in ("o", "t", "x"):
                raise ValueError(f"{path}:{i}: not a .kwy episode line: {line.strip()!r}")
            try:
                num, start, end, dur = (int(p) for p in parts[:4])
            except ValueError:
                raise ValueError(f"{path}:{i}: not a .kwy episode line: {line.strip()!r}") from None
            rows.append((num, start, end, dur, parts[4]))
    df = pd.DataFrame(rows, columns=["episode", "start", "end", "duration", "reason"])
    return KwyLog(keepers, takers, region, df)


def episodes_frame(rows: list[tuple], with_fields: bool = False) -> pd.DataFrame:
    """The episodes table of a run folder from rows in EPISODE_COLUMNS order, or with ``with_fields`` in
    EVAL_EPISODE_COLUMNS order (an evaluation's)."""
    df = pd.DataFrame(rows, columns=EVAL_EPISODE_COLUMNS if with_fields else EPISODE_COLUMNS)
    types = {"episode": np.int64, "start": np.int64, "end": np.int64, "duration": np.int64,
             "reason": str, "sim_hours": np.float64, "wall_s": np.float64}
    if with_fields:
        types = {"field": np.int64, "field_episode": np.int64, **types}
    return df.astype(types)


def write_kwy_atomic(path: Path, task: TaskSpec, df: pd.DataFrame) -> None:
    """The .kwy log of a finished episodes table, written to a temporary file and renamed into place."""
    def write(tmp: Path) -> None:
        with open(tmp, "w", encoding="ascii", newline="\n") as f:
            f.write(kwy_header(task))
            for r in df.itertuples(index=False):
                f.write(f"{r.episode}\t{r.start}\t{r.end}\t{r.duration}\t{r.reason}\n")

    write_atomic(path, write)


def write_parquet_atomic(df: pd.DataFrame, path: Path) -> None:
    """The table as parquet, written whole (atomic.write_atomic)."""
    write_atomic(path, lambda tmp: df.to_parquet(tmp, index=False))


@dataclass
class Summary:
    """Episode-duration statistics in seconds (§14.2) with a 95% interval for the mean.

    Over several fields the interval is a Student t interval over the per-field means: the fields are
    clusters (each keeps its see phases, §7.2), so the spread between fields counts. On one field
    (a training trial) it is the per-episode normal interval, which does not count the phase draw."""

    task: str  # configuration name (§3.1)
    episodes: int
    mean_s: float
    ci95_s: float
    median_s: float
    sd_s: float
    frac_out: float
    frac_taken: float
    frac_truncated: float
    sim_hours: float
    fields: int = 1
    field_sd_s: float = math.nan  # sd of the per-field means (nan on one field)
    interval: str = "episodes"  # "fields": t over the field means; "episodes": normal over the episodes

    @classmethod
    def of(cls, task: str, durations_cycles: np.ndarray, reasons: np.ndarray,
           fields: np.ndarray | None = None) -> "Summary":
        """The summary of episodes (durations in cycles, reasons 'o' / 't' / 'x'); ``fields``: each
        episode's field index (None: one field)."""
        d = np.asarray(durations_cycles, dtype=np.float64) / CYCLES_PER_SECOND
        n = len(d)
        sd = float(d.std(ddof=1)) if n > 1 else 0.0
        f = np.zeros(n, dtype=np.int64) if fields is None else np.asarray(fields)
        means = np.array([d[f == k].mean() for k in np.unique(f)])
        if len(means) > 1:
            field_sd, (_, ci), interval = float(means.std(ddof=1)), mean_ci(means), "fields"
        else:
            field_sd, (_, ci), interval = math.nan, normal_mean_ci(d), "episodes"
        return cls(task, n, float(d.mean()), ci, float(np.median(d)), sd,
                   float(np.mean(reasons == "o")), float(np.mean(reasons == "t")), float(np.mean(reasons == "x")),
                   float(np.sum(durations_cycles)) / CYCLES_PER_HOUR, len(means), field_sd, interval)

    def interval_text(self) -> str:
        """What the interval counts, in words."""
        if self.interval == "fields":
            return f"t over {self.fields} field means, between-field sd {self.field_sd_s:.2f} s"
        return "over episodes of one field: the see-phase draw is not counted"

    def line(self) -> str:
        return (f"{self.episodes} episodes on {self.fields} field{'s' if self.fields > 1 else ''}: "
                f"mean {self.mean_s:.2f} s (95% CI ±{self.ci95_s:.2f}, {self.interval_text()}), "
                f"median {self.median_s:.2f} s, sd {self.sd_s:.2f} s, "
                f"out {100 * self.frac_out:.1f}% / taken {100 * self.frac_taken:.1f}%"
                + (f" / truncated {100 * self.frac_truncated:.1f}%" if self.frac_truncated > 0 else "")
                + f", {self.sim_hours:.2f} simulated h")
