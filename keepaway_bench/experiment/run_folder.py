"""A self-describing run folder (DESIGN.md §5): run.json with config, versions and status."""

from __future__ import annotations

import json
import os
import platform
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from .. import __version__


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.write("\n")
    os.replace(tmp, path)


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=5)
        commit = out.stdout.strip()
        return commit if out.returncode == 0 and commit else None
    except (OSError, subprocess.SubprocessError):
        return None


def versions() -> dict[str, str]:
    import numba
    import numpy

    return {"keepaway_bench": __version__, "python": sys.version.split()[0], "numpy": numpy.__version__,
            "numba": numba.__version__}


class RunFolder:
    """Owns run.json; status goes running -> complete | failed."""

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        if path.exists() and any(path.iterdir()):
            raise FileExistsError(f"out: {str(path)!r} already exists and is not empty; choose another folder")
        path.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.started = time.time()
        self.meta = {
            **meta,
            "status": "running",
            "versions": versions(),
            "git_commit": _git_commit(),
            "host": socket.gethostname(),
            "platform": platform.platform(),
            "started_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        self._write()

    @classmethod
    def reopen(cls, path: Path) -> "RunFolder":
        """The run folder of a run that goes on (resume): status back to running, a resume recorded."""
        self = cls.__new__(cls)
        self.path = path
        self.meta = json.loads((path / "run.json").read_text())
        self.started = time.time() - float(self.meta.get("wall_s", 0.0))
        self.meta["status"] = "running"
        self.meta["resumed_at"] = self.meta.get("resumed_at", []) + [time.strftime("%Y-%m-%dT%H:%M:%S%z")]
        self._write()
        return self

    def _write(self) -> None:
        write_json_atomic(self.path / "run.json", self.meta)

    def finish(self, status: str, **results: Any) -> None:
        self.meta.update(results)
        self.meta["status"] = status
        self.meta["wall_s"] = round(time.time() - self.started, 3)
        self._write()
