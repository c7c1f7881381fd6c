"""Multirun sweeps: `keepaway-bench train -m ...` and `keepaway-bench eval -m ...` through Hydra's own
multirun machinery (its sweeper and the launcher chosen by ``hydra/launcher``: ``basic`` in this
process, ``joblib`` for local parallel runs).

    keepaway-bench train -m seed=0,1,2 task.perception=full,unrestricted budget.sim_hours=40
    keepaway-bench train -m +study=vision
    keepaway-bench eval -m algorithm=random,always_hold,handcoded seed=range(3)

Every job is one ordinary run (`run_train` / `run_eval`) whose run folder is the job's Hydra output
folder: ``<sweep dir>/<job number>`` (``hydra.sweep.dir``, default
``outputs/multirun/<command>/<date>_<time>``, or ``outputs/study/<name>/<date>_<time>`` with
``+study=<name>``; it also holds Hydra's ``multirun.yaml``). Studies (``configs/study/``) choose the
``local`` launcher (``configs/hydra/launcher/local.yaml``: joblib, all cores). Before anything is
launched, the overrides are checked (each sweep replaced by its first value), the sweep folder must be
new, empty, or the folder of the same sweep, and the Ray launcher's cluster must answer: each is one line
and no folder. A job that fails (any exception) is reported with its folder and the sweep goes on; the
failed jobs are listed at the end, and the command's exit code is 2 if any job failed or did not write a
complete run folder.

A sweep resumes: the same command into the same ``hydra.sweep.dir`` (its ``multirun.yaml`` names the same
config and the same overrides; the launcher may differ) keeps every job whose run folder is complete on the
job's own config and runs the others from the start (a stopped or failed job's folder is deleted first).
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import sys
import time
from pathlib import Path
from typing import Any, Callable

from ..task import ConfigError
from .run_folder import read_run_json, remove_run_folder

MULTIRUN_FLAGS = ("-m", "--multirun")
# Hydra writes no .hydra/ folder and no log file into a job's folder: the folder is the run folder,
# which must start empty, and run.json records the resolved config
QUIET = ["hydra.output_subdir=null", "hydra/job_logging=none", "hydra/hydra_logging=none"]
RAY_LAUNCHER = "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"


def first_values(args: list[str]) -> list[str]:
    """The overrides with every sweep (a,b / range(...) / choice(...)) replaced by its first value."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(args)
    except Exception as e:  # Hydra's OverrideParseException and friends
        raise ConfigError(f"config: {' '.join(str(e).split())}") from None
    out = []
    for o in parsed:
        if o.is_sweep_override():
            first = next(iter(o.sweep_string_iterator()), None)
            if first is None:
                raise ConfigError(f"{o.key_or_group}: the sweep {o.input_line!r} has no values")
            prefix = o.input_line.split(o.key_or_group, 1)[0]  # keep a leading + or ~
            out.append(f"{prefix}{o.key_or_group}={first}")
        else:
            out.append(o.input_line)
    return out


def _job_outcomes(sweep_dir: Path) -> tuple[list[Path], list[tuple[Path, str]]]:
    """Complete job folders, and the others with their status."""
    done, bad = [], []
    for job in sorted((p for p in sweep_dir.iterdir() if p.is_dir()), key=lambda p: (len(p.name), p.name)):
        meta = read_run_json(job)
        if meta is None:
            status = "no run.json"
        else:
            status = meta.get("status", "?") + (f": {meta['error']}" if meta.get("error") else "")
        if status == "complete":
            done.append(job)
        else:
            bad.append((job, status))
    return done, bad


def _same_sweep(root: Path, config_name: str, args: list[str]) -> bool:
    """``root`` holds this sweep: its multirun.yaml has the same config and the same (non-Hydra) overrides."""
    from omegaconf import OmegaConf

    try:
        saved = OmegaConf.load(root / "multirun.yaml")
        return bool(saved.hydra.job.config_name == config_name
                    and list(saved.hydra.overrides.task) == [a for a in args if not a.startswith(("hydra.", "hydra/"))])
    except Exception:  # no multirun.yaml, or not one Hydra wrote
        return False


def _kept(out: Path, cfg: dict[str, Any]) -> bool:
    """The job's folder already holds its run: run.json complete, on exactly this config (compared as
    run.json stores it, JSON)."""
    meta = read_run_json(out)
    return meta is not None and meta.get("status") == "complete" and meta.get("config") == json.loads(json.dumps(cfg))


def _ray_init(config_name: str, args: list[str]) -> dict[str, Any] | None:
    """The ``ray.init`` settings of the sweep's launcher when it is Hydra's Ray launcher, else None."""
    from hydra import compose, initialize_config_module
    from omegaconf import OmegaConf

    from .config import plugin_overrides

    with initialize_config_module(config_module="keepaway_bench.configs", version_base="1.3"):
        cfg = compose(config_name=config_name, overrides=[*plugin_overrides(), *first_values(args)],
                      return_hydra_config=True)
    if cfg.hydra.launcher.get("_target_") != RAY_LAUNCHER:
        return None
    return OmegaConf.to_container(cfg.hydra.launcher.ray.init, resolve=True)  # type: ignore[return-value]


def _join_ray(init: dict[str, Any]) -> None:
    """Connect to the cluster the Ray launcher is to use (it keeps a connection it finds), so that a cluster
    that is not there is one line before anything is written. A host:port is tried first for 3 s: Ray itself
    waits minutes for a cluster that does not answer."""
    import ray

    address = init.get("address")
    if address in (None, "local"):
        return  # the launcher starts a Ray of its own
    where = (os.environ.get("RAY_ADDRESS") or address) if address == "auto" else address
    missing = ConfigError(f"no Ray cluster at {where}: start one with `ray start --head`, or name a running one "
                          "with hydra.launcher.ray.init.address=<head>:6379")
    host, _, port = str(where).removeprefix("ray://").rpartition(":")
    if port.isdigit():
        try:
            socket.create_connection((host, int(port)), timeout=3).close()
        except OSError:
            raise missing from None
    try:
        ray.init(**init)
    except ConnectionError as e:  # also Ray's AuthenticationError
        if not port.isdigit():
            raise missing from None
        raise ConfigError(f"ray: cannot join the cluster at {where}: {_line(e)}") from None


def _line(e: BaseException) -> str:
    """An exception in one line: its type and the first line of its message."""
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0]}" if text else type(e).__name__


def run_multirun(command: str, config_name: str, args: list[str], runner: Callable[[dict[str, Any]], Any],
                 check: Callable[[dict[str, Any]], Any]) -> int:
    """Run the sweep of ``args`` (without -m) over ``runner``; print where the job folders are. ``check``
    validates the first job's config before anything is launched (e.g. train.validate)."""
    import hydra
    from hydra.core.hydra_config import HydraConfig

    from .config import compose_config, plugin_overrides, store_schemas, to_container

    if any(a.startswith(("out=", "resume=")) for a in args):
        raise ConfigError("out, resume: a sweep writes each job's run folder into the sweep folder "
                          "(hydra.sweep.dir=...); remove out= / resume=")
    # one-line errors for bad keys, types and values, before anything runs
    check(to_container(compose_config(config_name, first_values(args))))
    folder = next((a.split("=", 1)[1] for a in args if a.startswith("hydra.sweep.dir=")), None)
    if folder is None:
        study = next((a.split("=", 1)[1] for a in args if a.startswith("+study=")), None)
        where = f"study/{study}" if study else f"multirun/{command}"
        folder = f"outputs/{where}/{time.strftime('%Y-%m-%d_%H-%M-%S')}"
        args = [*args, f"hydra.sweep.dir={folder}"]
    root = Path(folder)
    resume = root.exists() and (not root.is_dir() or any(root.iterdir()))
    if resume and not _same_sweep(root, config_name, args):
        raise ConfigError(f"hydra.sweep.dir: {folder!r} already exists and is not empty; choose another folder "
                          "(the same command resumes the sweep that made it)")
    created = not root.exists()
    ray_init = _ray_init(config_name, args)

    @hydra.main(config_path="pkg://keepaway_bench.configs", config_name=config_name, version_base="1.3")
    def job(cfg: Any) -> None:
        hc = HydraConfig.get()
        out = Path(hc.runtime.output_dir)
        what = f"job {hc.job.num} ({' '.join(hc.overrides.task)})"
        job_cfg = {**to_container(cfg), "out": str(out), "progress": False}
        try:
            if resume and _kept(out, job_cfg):
                print(f"{what}: {out} (kept: complete)", flush=True)
                return
            if resume:
                remove_run_folder(out)
            runner(job_cfg)
            print(f"{what}: {out}", flush=True)
        except ConfigError as e:
            print(f"error: {what}: {e}", file=sys.stderr, flush=True)
        except Exception as e:  # the sweep goes on; the runners mark run.json failed
            print(f"error: {what}: {out}: {_line(e)}", file=sys.stderr, flush=True)

    store_schemas()
    argv = sys.argv
    sys.argv = [f"keepaway-bench {command}", "--multirun", *plugin_overrides(), *QUIET, *args]
    try:
        if ray_init is not None:
            _join_ray(ray_init)
        job()
    except SystemExit:  # Hydra printed a launcher's error and exits: the jobs that ran are listed below
        pass
    finally:
        sys.argv = argv
        ray = sys.modules.get("ray")
        if ray is not None and ray.is_initialized():  # the Ray launcher connects and leaves the connection open
            ray.shutdown()
        if created and root.is_dir() and {p.name for p in root.iterdir()} <= {"multirun.yaml"}:
            shutil.rmtree(root)  # launched nothing: no folder left behind
    if not root.exists():
        print("error: the sweep ran no job", file=sys.stderr)
        return 2
    done, bad = _job_outcomes(root)
    print(f"sweep folder: {root} ({len(done)} complete" + (f", {len(bad)} not complete" if bad else "") + ")")
    for path, status in bad:
        print(f"error: {path}: {status}", file=sys.stderr)
    return 2 if bad or not done else 0
