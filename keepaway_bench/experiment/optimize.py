"""`keepaway-bench optimize`: an Optuna search over one learner's settings (docs/training.md).

    keepaway-bench optimize algorithm=dqn trials=16 budget.sim_hours=10
    keepaway-bench optimize out=outputs/optimize/3v2-20x20/dqn/<time>      goes on with a killed search

Every trial is a train run (``trials/<k>/``) of the config with the settings that Optuna's TPE sampler
picks from the learner's search space (configs/search_space/<algorithm>.yaml: ``float: [low, high]``, ``int:
[low, high]``, either with ``log: true``, or ``choices: [...]``). A trial's frozen evaluations (every
``eval_every_sim_hours``) are the median pruner's steps; the last one, at the budget, is its value
(mean episode seconds, maximised). The study lives in ``study.db`` (SQLite) inside the search folder.

A search that is killed and run again with the same ``out=`` goes on with the same trials: trial k's
sampler is seeded with (seed, k), and k counts the finished trials, so the trial that was running when
the search was killed (marked failed in study.db) is run again with the same settings, and every later
one follows as in an uninterrupted search.
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from tqdm import tqdm

from ..atomic import write_atomic
from ..task import ConfigError, TaskSpec
from .agents import resolve_algorithm
from .config import TrainConfig
from .run_folder import FolderLock, write_json_atomic

STUDY_DB = "study.db"
SUMMARY = "optimize.json"
TRIALS_CSV = "trials.csv"
TRIALS = "trials"
KINDS = ("float", "int", "choices")
# the options that may differ when a search goes on (everything else must equal optimize.json's)
RESUMABLE = ("trials", "progress", "out")


@dataclasses.dataclass(frozen=True)
class Param:
    """One searched setting: a float or int range (``log`` scale or not) or a list of choices."""

    name: str
    kind: str
    low: float = 0.0
    high: float = 0.0
    log: bool = False
    choices: tuple = ()

    def distribution(self) -> Any:
        """The Optuna distribution (list choices such as net_arch are JSON strings there)."""
        import optuna.distributions as d

        if self.kind == "float":
            return d.FloatDistribution(self.low, self.high, log=self.log)
        if self.kind == "int":
            return d.IntDistribution(int(self.low), int(self.high), log=self.log)
        return d.CategoricalDistribution([json.dumps(c) if isinstance(c, list) else c for c in self.choices])

    def value(self, sampled: Any) -> Any:
        """The setting's value of a sampled one (a list back from its JSON string)."""
        if self.kind == "choices" and isinstance(sampled, str) and any(isinstance(c, list) for c in self.choices):
            return json.loads(sampled)
        return sampled


def search_file(cfg: dict[str, Any]) -> Path:
    """The search space file: cfg['search'], or configs/search_space/<algorithm>.yaml."""
    if cfg.get("search"):
        return Path(cfg["search"])
    from importlib.resources import files

    name = cfg["algorithm"]["name"]
    path = Path(str(files("keepaway_bench.configs") / "search_space" / f"{name}.yaml"))
    if not path.is_file():
        have = sorted(p.stem for p in path.parent.glob("*.yaml"))
        raise ConfigError(f"search: no search space for {name!r} (configs/search_space/{name}.yaml); give "
                          f"search=<file.yaml>, or use an algorithm that has one: {', '.join(have)}")
    return path


def read_search_space(path: Path, config_fields: list[str]) -> list[Param]:
    """The Params of a search space file; ConfigError (one line) for a missing, empty or wrong one."""
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ConfigError(f"search: {str(path)!r} cannot be read as YAML ({type(e).__name__})") from None
    if raw is None or raw == {}:
        raise ConfigError(f"search: {str(path)!r} is an empty search space; allowed: one entry or more, "
                          "<setting>: {float: [low, high]} | {int: [low, high]} | {choices: [...]}")
    if not isinstance(raw, dict):
        raise ConfigError(f"search: {str(path)!r} must map settings to ranges, not hold a {type(raw).__name__}")
    params = []
    for name, spec in raw.items():
        where = f"search: {path.name}: {name}"
        if name not in config_fields:
            raise ConfigError(f"{where}: not a setting of the algorithm; allowed: {', '.join(config_fields)}")
        kinds = [k for k in KINDS if isinstance(spec, dict) and k in spec]
        extra = sorted(set(spec) - {*KINDS, "log"}) if isinstance(spec, dict) else []
        if len(kinds) != 1 or extra:
            raise ConfigError(f"{where}: give exactly one of float: [low, high], int: [low, high], choices: [...] "
                              "(and log: true for a log-scaled range)")
        kind, values, log = kinds[0], spec[kinds[0]], spec.get("log", False)
        if not isinstance(log, bool) or (log and kind == "choices"):
            raise ConfigError(f"{where}: log must be true or false, and only with float or int")
        if kind == "choices":
            if not isinstance(values, list) or not values:
                raise ConfigError(f"{where}: choices must be a non-empty list")
            params.append(Param(name, kind, choices=tuple(values)))
            continue
        number = (int,) if kind == "int" else (int, float)
        if (not isinstance(values, list) or len(values) != 2
                or not all(isinstance(v, number) and not isinstance(v, bool) for v in values)
                or not values[0] < values[1] or (log and values[0] <= 0)):
            raise ConfigError(f"{where}: {kind} must be [low, high] with low < high"
                              + (" and low > 0 (log scale)" if log else "") + (" (integers)" if kind == "int" else ""))
        params.append(Param(name, kind, float(values[0]), float(values[1]), log))
    return params


def trial_config(cfg: dict[str, Any], settings: dict[str, Any], out: Path) -> dict[str, Any]:
    """The train config of one trial: train's defaults with the search's task, budget, seed and
    evaluations, the algorithm with ``settings``, one checkpoint at the end and no progress bar."""
    base = dataclasses.asdict(TrainConfig())
    hours = float(cfg["budget"]["sim_hours"])
    return {**base, "task": cfg["task"], "algorithm": {**cfg["algorithm"], **settings}, "budget": dict(cfg["budget"]),
            "seed": cfg["seed"], "out": str(out), "progress": False, "checkpoint_every_sim_hours": hours,
            "eval_every_sim_hours": float(cfg["eval_every_sim_hours"]), "eval_episodes": cfg["eval_episodes"],
            "eval_fields": cfg["eval_fields"]}


def _positive_int(cfg: dict[str, Any], key: str, low: int) -> int:
    parts = key.split(".")
    v: Any = cfg
    for p in parts:
        v = v[p]
    if isinstance(v, bool) or not isinstance(v, int) or v < low:
        raise ConfigError(f"{key}: {v!r} is not allowed; allowed: integers >= {low}")
    return v


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, list[Param]]:
    """Everything checked before a search folder exists: the learner, its search space, the budget and
    the pruner's evaluations, and one trial's train config (its defaults)."""
    from . import train

    _positive_int(cfg, "trials", 1)
    for key in ("sampler.startup_trials", "pruner.startup_trials", "pruner.warmup_evals"):
        _positive_int(cfg, key, 0)
    task = TaskSpec.from_mapping(cfg["task"])
    entry, _ = resolve_algorithm(cfg, learner=True, task=task)
    fields = [f.name for f in dataclasses.fields(entry.config_cls) if f.name != "name"]
    params = read_search_space(search_file(cfg), fields)
    hours = cfg["budget"].get("sim_hours")
    if hours is None or cfg["budget"].get("episodes") is not None:
        raise ConfigError("budget: optimize needs budget.sim_hours (its evaluations fall on simulated hours) "
                          "and budget.episodes=null")
    every = cfg["eval_every_sim_hours"]
    if not (isinstance(every, (int, float)) and not isinstance(every, bool) and 0 < every <= hours
            and math.isfinite(every)):
        raise ConfigError(f"eval_every_sim_hours: {every!r} is not allowed; allowed: a number > 0 and at most "
                          f"budget.sim_hours ({hours:g})")
    train.validate(trial_config(cfg, {}, Path("unused")))
    return task, params


def _trial_seed(seed: int, k: int) -> int:
    """Trial k's sampler seed: the same for the same (seed, k) in every session of a search."""
    return int(np.random.SeedSequence([seed, k]).generate_state(1)[0])


def _search_config(cfg: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in cfg.items() if k not in RESUMABLE}


def default_out(task: TaskSpec, name: str) -> Path:
    return Path("outputs") / "optimize" / task.task_id / name / time.strftime("%Y-%m-%d_%H-%M-%S")


def _open_folder(cfg: dict[str, Any], task: TaskSpec) -> Path:
    """The search folder: a new one (optimize.json written first), or an existing one whose search
    config equals this one (ConfigError naming the first difference otherwise)."""
    out = Path(cfg["out"]) if cfg.get("out") else default_out(task, cfg["algorithm"]["name"])
    summary = out / SUMMARY
    if summary.exists():
        try:
            old = json.loads(summary.read_text())["config"]
        except (OSError, ValueError, KeyError) as e:
            raise ConfigError(f"out: {str(summary)!r} is not an optimize summary ({type(e).__name__})") from None
        new = json.loads(json.dumps(_search_config(cfg)))
        diff = [k for k in sorted(set(old) | set(new)) if old.get(k) != new.get(k)]
        if diff:
            raise ConfigError(f"out: {str(out)!r} holds a search with another {diff[0]} (only {', '.join(RESUMABLE)} "
                              "may change when a search goes on); give another out=")
        return out
    if out.exists() and any(out.iterdir()):
        raise ConfigError(f"out: {str(out)!r} exists and holds no search ({SUMMARY}); give a new or empty folder")
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(summary, {"command": "optimize", "config": _search_config(cfg), "best": None})
    return out


def override_line(cfg: dict[str, Any], settings: dict[str, Any], default_task: dict[str, Any]) -> str:
    """The train command line of the task and the settings (floats with every digit)."""
    def text(v: Any) -> str:
        if isinstance(v, list):
            return "[" + ",".join(text(x) for x in v) + "]"
        if v is None:
            return "null"
        if isinstance(v, bool):
            return str(v).lower()
        return repr(v) if isinstance(v, float) else str(v)

    task = [f"task.{k}={text(v)}" for k, v in cfg["task"].items() if default_task.get(k) != v]
    algorithm = [f"algorithm.{k}={text(v)}" for k, v in settings.items()]
    return " ".join(["keepaway-bench train", *task, f"algorithm={cfg['algorithm']['name']}", *algorithm])


def _cell(v: Any) -> Any:
    """A setting in trials.csv: numbers and text as they are, a list as JSON."""
    return json.dumps(v) if isinstance(v, list) else v


def _write_tables(out: Path, study: Any, params: list[Param]) -> None:
    """trials.csv: one row per trial (Optuna's number, our index k, state, value, settings, pruned_at)."""
    import pandas as pd

    rows = []
    for t in study.get_trials(deepcopy=False):
        rows.append({"number": t.number, "k": t.user_attrs.get("k"), "state": t.state.name,
                     "value": t.value if t.value is not None else float("nan"),
                     "evaluations": len(t.intermediate_values),
                     **{p.name: _cell(p.value(t.params[p.name])) if p.name in t.params else "" for p in params}})
    write_atomic(out / TRIALS_CSV, lambda tmp: pd.DataFrame(rows).to_csv(tmp, index=False))


def run_optimize(cfg: dict[str, Any]) -> tuple[Path, dict[str, Any]]:
    """Run (or go on with) the search; the search folder and its summary (optimize.json's content)."""
    import optuna
    from optuna.trial import TrialState

    from . import train
    from .config import compose_config, to_container

    task, params = validate(cfg)
    out = _open_folder(cfg, task)
    lock = FolderLock(out)
    try:
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        storage = optuna.storages.RDBStorage(f"sqlite:///{(out / STUDY_DB).resolve()}")
        study = optuna.create_study(study_name="optimize", storage=storage, direction="maximize",
                                    load_if_exists=True)
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING, TrialState.WAITING)):
            storage.set_trial_state_values(t._trial_id, TrialState.FAIL)  # killed with the search before
        pruner = optuna.pruners.MedianPruner(n_startup_trials=cfg["pruner"]["startup_trials"],
                                             n_warmup_steps=cfg["pruner"]["warmup_evals"])
        distributions = {p.name: p.distribution() for p in params}
        hours = float(cfg["budget"]["sim_hours"])
        finished = (TrialState.COMPLETE, TrialState.PRUNED)
        done = len(study.get_trials(deepcopy=False, states=finished))
        bar = tqdm(total=cfg["trials"], initial=min(done, cfg["trials"]), unit="trial",
                   desc=f"optimize {cfg['algorithm']['name']} {task.name}", disable=not cfg.get("progress", True),
                   file=sys.stderr, dynamic_ncols=True)
        try:
            for k in range(done, cfg["trials"]):
                sampler = optuna.samplers.TPESampler(n_startup_trials=cfg["sampler"]["startup_trials"],
                                                     seed=_trial_seed(cfg["seed"], k))
                study.sampler, study.pruner = sampler, pruner
                trial = study.ask(distributions)
                trial.set_user_attr("k", k)
                settings = {p.name: p.value(trial.params[p.name]) for p in params}
                folder = out / TRIALS / str(k)
                if folder.exists():  # the run of a trial killed with the search: it is run again
                    shutil.rmtree(folder)
                evaluations = 0

                def prune(sim_hours: float, mean_s: float) -> bool:
                    nonlocal evaluations
                    trial.report(mean_s, evaluations)
                    evaluations += 1
                    return sim_hours < hours - 1e-9 and trial.should_prune()

                try:
                    run_out, _ = train.run_train(trial_config(cfg, settings, folder), on_evaluation=prune)
                except BaseException:
                    study.tell(trial, state=TrialState.FAIL)
                    raise
                meta = json.loads((Path(run_out) / "run.json").read_text())
                if meta["status"] == "pruned":
                    study.tell(trial, state=TrialState.PRUNED)
                else:
                    study.tell(trial, meta["last_evaluation"]["mean_s"])
                _write_tables(out, study, params)
                summary = _summary(cfg, study, params, out, to_container(compose_config("optimize", []))["task"])
                write_json_atomic(out / SUMMARY, summary)
                bar.update(1)
                if summary["best"]:
                    bar.set_postfix(best_s=f"{summary['best']['value']:.2f}")
        finally:
            bar.close()
        summary = _summary(cfg, study, params, out, to_container(compose_config("optimize", []))["task"])
        _write_tables(out, study, params)
        write_json_atomic(out / SUMMARY, summary)
    finally:
        lock.release()
    return out, summary


def _summary(cfg: dict[str, Any], study: Any, params: list[Param], out: Path,
             default_task: dict[str, Any]) -> dict[str, Any]:
    from optuna.trial import TrialState

    trials = study.get_trials(deepcopy=False)
    counts = {s.name.lower(): sum(t.state == s for t in trials)
              for s in (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)}
    best = None
    if counts["complete"]:
        t = study.best_trial
        settings = {p.name: p.value(t.params[p.name]) for p in params}
        best = {"k": t.user_attrs.get("k"), "value": t.value, "settings": settings,
                "run": str(out / TRIALS / str(t.user_attrs.get("k"))),
                "train": override_line(cfg, settings, default_task)}
    return {"command": "optimize", "config": _search_config(cfg), "trials": counts, "best": best}
