"""A self-describing run folder (docs/training.md): run.json with config, versions and status."""

from __future__ import annotations

import fcntl
import json
import os
import platform
import signal
import shutil
import socket
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from .. import __version__
from ..atomic import write_atomic
from ..task import ConfigError, TaskSpec, env_version

LOCK = ".lock"  # in a run folder while a process writes it (FolderLock); gone when it is done


def read_run_json(folder: str | Path) -> dict[str, Any] | None:
    """``folder``/run.json as a dict, None where it is missing or not a JSON object: the one reader of a
    run's status for the tools that skip or redo runs (resumed sweeps, fidelity, nested train runs)."""
    try:
        meta = json.loads((Path(folder) / "run.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        return None
    return meta if isinstance(meta, dict) else None


def run_complete(folder: str | Path) -> bool:
    """Whether ``folder`` holds a run that finished (run.json's status ``complete``)."""
    meta = read_run_json(folder)
    return meta is not None and meta.get("status") == "complete"


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """``data`` as indented JSON with sorted keys (run.json, state.json), written whole (atomic.write_atomic)."""
    write_atomic(path, lambda tmp: tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n", encoding="utf-8"))


def _git_commit() -> str | None:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=5)
        commit = out.stdout.strip()
        return commit if out.returncode == 0 and commit else None
    except (OSError, subprocess.SubprocessError):
        return None


def task_fields(task: TaskSpec) -> dict[str, str]:
    """run.json's description of the run's task: its configuration name (§3.1), its task id, and the
    env version of its dynamics (``env_version``: "v0", "v1", the suffix of the gymnasium ids)."""
    return {"task": task.name, "task_id": task.task_id, "env_version": env_version(task)}


def recorded_task(meta: dict[str, Any]) -> dict[str, Any]:
    """``meta`` (a run.json) with its config's task as the run played it: a run folder written before
    TaskSpec had ``version`` (package 0.1.0) played version 0, which is no longer the default, so the
    missing field is filled in with 0 (its other task fields were all recorded)."""
    config = meta.get("config") if isinstance(meta, dict) else None
    task = config.get("task") if isinstance(config, dict) else None
    if isinstance(task, dict):
        task.setdefault("version", 0)
    return meta


def versions() -> dict[str, str]:
    import numba
    import numpy

    return {"keepaway_bench": __version__, "python": sys.version.split()[0], "numpy": numpy.__version__,
            "numba": numba.__version__}


class FolderLock:
    """An exclusive, non-blocking ``flock`` on <folder>/.lock, which holds the pid of the process that
    writes the folder; released (and the file removed) by :meth:`release`, or by the process's end. A
    second process gets a one-line ConfigError. A .lock that nobody holds (its process was killed) is
    taken over."""

    def __init__(self, folder: Path, option: str = "out") -> None:
        path = folder / LOCK
        while True:
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as e:
                raise ConfigError(f"{option}: cannot write into {str(folder)!r} ({e.strerror or type(e).__name__})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = os.pread(fd, 32, 0).decode("ascii", "replace").strip() or "unknown"
                os.close(fd)
                raise ConfigError(f"run folder {folder} is in use by another process (pid {pid})") from None
            try:  # the lock holds only on the file that is still there (a releasing process removes it)
                same = os.path.samestat(os.fstat(fd), os.stat(path))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode("ascii"), 0)
        self.path, self._fd = path, fd

    def release(self) -> None:
        """Remove the lock file, then unlock; a second call does nothing."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        except OSError:
            pass  # a folder made read-only since: the lock file stays, unlocked
        os.close(self._fd)
        self._fd = None


def remove_run_folder(folder: Path, option: str = "out") -> None:
    """Delete an incomplete run folder to start it again, unless a process holds its lock (a one-line
    ConfigError then): a rerun must not pull a folder from under a run that is still writing it."""
    if not folder.exists():
        return
    lock = FolderLock(folder, option)
    try:
        shutil.rmtree(folder)
    finally:
        lock.release()


class Terminated(KeyboardInterrupt):
    """SIGTERM during a run, raised where the run is (sigterm_interrupts): handled like Ctrl-C, the run
    marked interrupted; the command's exit code is 143 (128 + SIGTERM)."""

    exit_code = 143


_SIGTERM = {"handled": False}  # set by RunFolder.guard once a Terminated has reached it


def acknowledge_interrupt(e: BaseException) -> None:
    """The code that caught ``e`` handles it: a Terminated is not sent again (sigterm_interrupts), so the
    clean-up after it runs to its end."""
    if isinstance(e, Terminated):
        _SIGTERM["handled"] = True


@contextmanager
def sigterm_interrupts() -> Iterator[None]:
    """While the body runs, SIGTERM raises :class:`Terminated` in the main thread; outside the main
    thread nothing changes. Also a decorator. An exception raised inside a ctypes callback (numba's
    compiler calls back into Python while it loads its cache) is printed and dropped by ctypes, so until
    the run's guard has the Terminated the signal is sent again every 0.5 s; after that (while the run is
    being marked) further SIGTERMs are ignored."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _SIGTERM["handled"] = False
    done = threading.Event()

    def redeliver() -> None:
        while not done.wait(0.5) and not _SIGTERM["handled"]:
            os.kill(os.getpid(), signal.SIGTERM)

    def terminate(signum: int, frame: Any) -> None:
        if _SIGTERM["handled"] or done.is_set():
            return
        if not any(t.name == "sigterm-redeliver" for t in threading.enumerate()):
            threading.Thread(target=redeliver, name="sigterm-redeliver", daemon=True).start()
        raise Terminated("SIGTERM")

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        done.set()
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


def run_files(path: Path) -> list[Path]:
    """The entries of a run folder, without its lock file."""
    return [p for p in path.iterdir() if p.name != LOCK]


class RunFolder:
    """Owns run.json; status goes running -> complete | interrupted | failed. The folder is locked (FolderLock) from
    the start to :meth:`finish` (or :meth:`release`)."""

    def __init__(self, path: Path, meta: dict[str, Any]) -> None:
        if path.exists() and not path.is_dir():
            raise ConfigError(f"out: {str(path)!r} is a file, not a folder; choose a folder")
        if path.is_dir() and run_files(path):
            raise FileExistsError(f"out: {str(path)!r} already exists and is not empty; choose another folder")
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise ConfigError(f"out: cannot create {str(path)!r} ({e.strerror or type(e).__name__})") from None
        self.lock = FolderLock(path)
        if run_files(path):  # another process started a run here meanwhile
            self.lock.release()
            raise FileExistsError(f"out: {str(path)!r} already exists and is not empty; choose another folder")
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
        try:
            self._write()
        except OSError as e:
            self.lock.release()
            raise ConfigError(f"out: cannot write into {str(path)!r} ({e.strerror or type(e).__name__})") from None

    @classmethod
    def reopen(cls, path: Path, option: str = "resume") -> "RunFolder":
        """The run folder of a run that goes on (resume), locked, with run.json read and nothing written
        yet (:meth:`resumed` does). A complete run is a ConfigError: nothing to resume."""
        self = cls.__new__(cls)
        self.path = path
        self.lock = FolderLock(path, option)
        try:
            self.meta = recorded_task(json.loads((path / "run.json").read_text()))
            if self.meta.get("status") == "complete":
                raise ConfigError(f"{option}: {path} is complete; nothing to resume")
        except BaseException:
            self.lock.release()
            raise
        self.started = time.time() - float(self.meta.get("wall_s", 0.0))
        return self

    def resumed(self) -> None:
        """Status back to running, the resume recorded in run.json."""
        self.meta["status"] = "running"
        self.meta["resumed_at"] = self.meta.get("resumed_at", []) + [time.strftime("%Y-%m-%dT%H:%M:%S%z")]
        self._write()

    def _write(self) -> None:
        write_json_atomic(self.path / "run.json", self.meta)

    def release(self) -> None:
        """Unlock the folder (finish does)."""
        self.lock.release()

    @contextmanager
    def guard(self) -> Iterator[None]:
        """The run's body: an exception that leaves it marks the run (finish) and goes on: status
        interrupted for Ctrl-C and SIGTERM (a KeyboardInterrupt, Terminated), failed for the others."""
        try:
            yield
        except BaseException as e:
            acknowledge_interrupt(e)
            self.finish("interrupted" if isinstance(e, KeyboardInterrupt) else "failed",
                        error=f"{type(e).__name__}: {e}")
            raise

    def finish(self, status: str, **results: Any) -> None:
        self.meta.update(results)
        self.meta["status"] = status
        self.meta["wall_s"] = round(time.time() - self.started, 3)
        try:
            self._write()
        finally:
            self.release()
