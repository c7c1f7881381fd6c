"""Episode replays of a run folder: an animated GIF, a self-contained HTML player or an rcssserver game log
(rcg, for rcssmonitor and :func:`rcg.read_rcg`) (``keepaway-bench render``).

    keepaway-bench render run=<eval or train run folder> [episode=1] out=replay.html|.gif|.rcg|.rcg.gz [fps=10]

The episode is re-simulated from what the run folder recorded (:func:`replay.capture`); an eval run's
episode is checked against its episodes.parquet row.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from ..atomic import write_atomic
from ..options import parse_options
from ..task import CYCLES_PER_SECOND, ConfigError
from .rcg import RcgError, RcgLog, read_rcg, write_rcg
from .replay import Decision, Replay, capture

__all__ = ["Decision", "RcgError", "RcgLog", "Replay", "capture", "main", "read_rcg", "render", "write", "write_rcg"]

SUFFIXES = (".gif", ".html", ".rcg", ".rcg.gz")
DEFAULTS = {"run": "", "episode": "1", "out": "", "fps": "10"}
MAX_FPS = 50.0  # GIF delays below 20 ms are not shown as such by browsers


def suffix(path: Path) -> str:
    """The output kind of ``path``: one of SUFFIXES (.rcg.gz counts as one suffix), else its last suffix."""
    name = path.name.lower()
    return next((s for s in SUFFIXES if name.endswith(s) and len(name) > len(s)), path.suffix.lower())


def check_out(out: str | os.PathLike) -> Path:
    path = Path(out)
    if not str(out) or suffix(path) not in SUFFIXES:
        raise ConfigError(f"out: {str(out)!r} is not allowed; allowed: a file ending in {', '.join(SUFFIXES[:-1])} "
                          f"or {SUFFIXES[-1]}")
    return path


def check_fps(fps: object) -> float:
    try:
        v = float(fps)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        v = math.nan
    if isinstance(fps, bool) or not math.isfinite(v) or not 0 < v <= MAX_FPS:
        raise ConfigError(f"fps: {fps!r} is not allowed; allowed: a number in (0, {MAX_FPS:g}] (10 is real time)")
    return v


def write(replay: Replay, out: str | os.PathLike, fps: float = 10.0) -> int:
    """Write ``replay`` to ``out`` (.gif, .html, .rcg or .rcg.gz by its suffix; fps does not apply to a game
    log) atomically (a temporary file renamed over it); returns the file's size in bytes."""
    path = check_out(out)
    fps = check_fps(fps)
    from .gif import write_gif
    from .html import write_html

    kind = suffix(path)
    writers = {".gif": write_gif, ".html": write_html,
               ".rcg": lambda r, p, _fps: write_rcg(p, r, gz=False),
               ".rcg.gz": lambda r, p, _fps: write_rcg(p, r, gz=True)}
    writer = writers[kind]
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, lambda tmp: writer(replay, tmp, fps))
    return path.stat().st_size


def render(run: str | os.PathLike, out: str | os.PathLike, episode: int = 1, fps: float = 10.0) -> Replay:
    """Capture episode ``episode`` of the run folder ``run`` and write it to ``out``; every option is checked
    before anything is simulated or written."""
    check_out(out)
    check_fps(fps)
    replay = capture(run, episode)
    write(replay, out, fps)
    return replay


def main(args: list[str]) -> int:
    """``keepaway-bench render``: bad options raise ConfigError (the CLI prints it and exits 2)."""
    opts = parse_options(args, DEFAULTS, "render")
    if not opts["run"]:
        raise ConfigError("run: missing; allowed: run=<eval or train run folder>")
    try:
        episode = int(opts["episode"])
    except ValueError:
        raise ConfigError(f"episode: {opts['episode']!r} is not allowed; allowed: integers >= 1") from None
    if episode < 1:
        raise ConfigError(f"episode: {episode} is not allowed; allowed: integers >= 1")
    out = check_out(opts["out"])
    fps = check_fps(opts["fps"])
    r = render(opts["run"], out, episode, fps)
    ep = r.episode
    print(f"episode {ep.number} of {opts['run']}: cycles {ep.start}..{ep.end} "
          f"({ep.duration / CYCLES_PER_SECOND:.1f} s, {ep.reason}), {r.frames} frames, {len(r.decisions)} decisions")
    print(f"wrote {out} ({out.stat().st_size / 1024:.1f} KiB)")
    return 0
