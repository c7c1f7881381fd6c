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
``local`` launcher (``configs/hydra/launcher/local.yaml``: joblib, all cores). The overrides
are checked once before anything is launched (each sweep replaced by its first value), so a wrong key or
type is one line and no folder. A job that fails is reported with its folder and the sweep goes on; the
command's exit code is 2 if any job failed or did not write a complete run folder.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Callable

from ..task import ConfigError

MULTIRUN_FLAGS = ("-m", "--multirun")
# Hydra writes no .hydra/ folder and no log file into a job's folder: the folder is the run folder,
# which must start empty, and run.json records the resolved config
QUIET = ["hydra.output_subdir=null", "hydra/job_logging=none", "hydra/hydra_logging=none"]


def _first_values(args: list[str]) -> list[str]:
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
        try:
            status = json.loads((job / "run.json").read_text()).get("status", "?")
        except (OSError, ValueError):
            status = "no run.json"
        if status == "complete":
            done.append(job)
        else:
            bad.append((job, status))
    return done, bad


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
    check(to_container(compose_config(config_name, _first_values(args))))
    if not any(a.startswith("hydra.sweep.dir=") for a in args):
        study = next((a.split("=", 1)[1] for a in args if a.startswith("+study=")), None)
        where = f"study/{study}" if study else f"multirun/{command}"
        args = [*args, f"hydra.sweep.dir=outputs/{where}/{time.strftime('%Y-%m-%d_%H-%M-%S')}"]
    sweep_dir: list[Path] = []

    @hydra.main(config_path="pkg://keepaway_bench.configs", config_name=config_name, version_base="1.3")
    def job(cfg: Any) -> None:
        hc = HydraConfig.get()
        out = Path(hc.runtime.output_dir)
        sweep_dir.append(Path(hc.sweep.dir))
        overrides = " ".join(hc.overrides.task)
        try:
            runner({**to_container(cfg), "out": str(out), "progress": False})
            print(f"job {hc.job.num} ({overrides}): {out}", flush=True)
        except ConfigError as e:
            print(f"error: job {hc.job.num} ({overrides}): {e}", file=sys.stderr, flush=True)

    store_schemas()
    argv = sys.argv
    sys.argv = [f"keepaway-bench {command}", "--multirun", *plugin_overrides(), *QUIET, *args]
    try:
        job()
    finally:
        sys.argv = argv
        ray = sys.modules.get("ray")
        if ray is not None and ray.is_initialized():  # the Ray launcher connects and leaves the connection open
            ray.shutdown()
    folder = next((a.split("=", 1)[1] for a in args if a.startswith("hydra.sweep.dir=")), None)
    root = Path(folder) if folder else (sweep_dir[0] if sweep_dir else None)
    if root is None or not root.exists():
        print("error: the sweep ran no job", file=sys.stderr)
        return 2
    done, bad = _job_outcomes(root)
    print(f"sweep folder: {root} ({len(done)} complete" + (f", {len(bad)} not complete" if bad else "") + ")")
    for path, status in bad:
        print(f"error: {path}: {status}", file=sys.stderr)
    return 2 if bad or not done else 0
