"""A train run's checkpoint/ folder: written so that a kill at any point leaves a complete one, found
and settled after a kill, and its state.json read with every field checked (docs/training.md)."""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any, Callable

from ..task import CYCLES_PER_HOUR, ConfigError
from .run_folder import write_json_atomic

EPS_HOURS = 1e-9  # below one cycle: a sum of checkpoint or evaluation intervals that float rounding put past the hour it names

CHECKPOINT, CHECKPOINT_TMP, CHECKPOINT_OLD = "checkpoint", "checkpoint.tmp", "checkpoint.old"
COMPLETE = ".complete"  # written last into checkpoint.tmp/: every file of the write, with its size


def write_checkpoint(out: Path, fill: Callable[[Path], None]) -> None:
    """out/checkpoint/, written so that a kill at any point leaves a complete checkpoint: ``fill`` writes
    checkpoint.tmp/, its files are synced, the marker .complete is written last, and settle_checkpoint
    renames the new folder into place (the previous one through checkpoint.old/)."""
    settle_checkpoint(out)  # the leftovers of a write that was killed
    tmp = out / CHECKPOINT_TMP
    tmp.mkdir()
    fill(tmp)
    files = {}
    for p in sorted(tmp.rglob("*")):
        if p.is_file():
            with open(p, "rb") as f:
                os.fsync(f.fileno())
            files[p.relative_to(tmp).as_posix()] = p.stat().st_size
    write_json_atomic(tmp / COMPLETE, {"files": files})
    settle_checkpoint(out)


def _complete(folder: Path) -> bool:
    """Whether ``folder`` (a checkpoint.tmp/) holds a finished write: its marker, and every file it lists
    at its size."""
    try:
        files = json.loads((folder / COMPLETE).read_text())["files"]
        return all((folder / name).stat().st_size == size for name, size in files.items())
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return False


def find_checkpoint(out: Path) -> Path | None:
    """The newest complete checkpoint of run folder ``out``, found without changing anything: a finished
    checkpoint.tmp/, else checkpoint/, else checkpoint.old/ (a write killed between its renames); None
    when there is none."""
    if _complete(out / CHECKPOINT_TMP):
        return out / CHECKPOINT_TMP
    return next((p for p in (out / CHECKPOINT, out / CHECKPOINT_OLD) if p.is_dir()), None)


def settle_checkpoint(out: Path) -> None:
    """Leave ``out`` with one checkpoint/, the one find_checkpoint finds, and no checkpoint.tmp/ or
    checkpoint.old/: the end of every write, and of a write that was killed (resume). A kill between
    any two steps leaves a folder that find_checkpoint reads the same way."""
    tmp, final, old = out / CHECKPOINT_TMP, out / CHECKPOINT, out / CHECKPOINT_OLD
    if _complete(tmp):
        if final.exists():
            if old.exists():
                shutil.rmtree(old)
            os.replace(final, old)
        os.replace(tmp, final)
    elif tmp.exists():
        shutil.rmtree(tmp)
    if old.exists():
        if final.exists():
            shutil.rmtree(old)
        else:
            os.replace(old, final)
    if final.exists():
        (final / COMPLETE).unlink(missing_ok=True)


_MISSING = object()


def is_number(v: Any, low: float = 0.0, integer: bool = False) -> bool:
    """``v`` is a finite number >= ``low`` (an int with ``integer``), not a bool."""
    kinds = int if integer else (int, float)
    return isinstance(v, kinds) and not isinstance(v, bool) and math.isfinite(v) and v >= low


def read_state(ck: Path, option: str, task: str, config: dict[str, Any] | None = None) -> dict[str, Any]:
    """``ck``/state.json with every field checked: types and ranges, the task it was written for, and for
    a resume (``config``: the run's config) the config and the next checkpoint and evaluation points.
    Anything else is a one-line ConfigError naming the field and what is allowed. Every reader of a
    checkpoint (resume, eval run=, teammates=, init_from=) goes through here."""
    path = ck / "state.json"
    try:
        state = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ConfigError(f"{option}: {ck} has no readable checkpoint ({type(e).__name__})") from None
    if not isinstance(state, dict):
        raise ConfigError(f"{option}: {path}: {type(state).__name__} is not allowed; allowed: a JSON object")

    def check(name: str, ok: Callable[[Any], bool], allowed: str) -> None:
        v = state.get(name, _MISSING)
        if v is _MISSING:
            raise ConfigError(f"{option}: {path}: {name} is missing; allowed: {allowed}")
        if not ok(v):
            raise ConfigError(f"{option}: {path}: {name}: {v!r} is not allowed; allowed: {allowed}")

    check("task", lambda v: isinstance(v, str), "a task configuration name")
    for name in ("episodes", "cycles", "decisions"):
        check(name, lambda v: is_number(v, integer=True), "integers >= 0")
    check("wall_s", is_number, "a finite number >= 0")
    check("config", lambda v: isinstance(v, dict), "the run's config (a JSON object)")
    if state["task"] != task:
        raise ConfigError(f"{option}: {ck} was written for task {state['task']!r}, the run is {task!r}")
    if config is None:
        return state
    if state["config"] != config:
        raise ConfigError(f"{option}: {ck} was written for another configuration")
    hours = state["cycles"] / CYCLES_PER_HOUR
    every = float(config["checkpoint_every_sim_hours"])
    check("next_checkpoint", lambda v: is_number(v) and 0 < v <= hours + every + EPS_HOURS,
          f"a number in (0, {hours + every:.6g}] (at most checkpoint_every_sim_hours past the checkpoint's "
          f"{hours:.6g} h)")
    ev = config.get("eval_every_sim_hours")
    if ev is None:
        check("next_eval", lambda v: v is None, "null (the run has no frozen evaluations)")
    else:
        check("next_eval", lambda v: is_number(v) and 0 < v <= hours + ev + EPS_HOURS,
              f"a number in (0, {hours + ev:.6g}] (at most eval_every_sim_hours past the checkpoint's {hours:.6g} h)")
    return state
