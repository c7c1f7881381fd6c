"""`keepaway-bench train`: train one learner per keeper for a budget of simulated hours (docs/training.md).

    keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0
    keepaway-bench train resume=outputs/train/3v2-20x20/sarsa/<time>

The run folder holds run.json, episodes.kwy (flushed per episode), episodes.parquet, curve.png (the
learning curve of spec §14.2) and checkpoint/ (every keeper's learner, the simulator and the
bookkeeping, written atomically every ``checkpoint_every_sim_hours``, at an episode end). A resumed run
continues exactly as the uninterrupted run would have: same seed, same episodes.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..algorithms import registry
from ..algorithms.base import AlgorithmEntry, torch_threads
from ..analysis.curves import WINDOW, learning_curve
from ..atomic import write_atomic
from ..game import Episode, Game
from ..sim.native_policy import POLICY_EXTERNAL
from ..task import CYCLES_PER_HOUR, CYCLES_PER_SECOND, STANDARD_TASKS, ConfigError, TaskSpec, env_version
from .agents import (
    PRETRAINED,
    fixed_teammates,
    init_source,
    load_agents,
    read_train_run,
    resolve_algorithm,
    transfer_from_run,
)
from .checkpoint import (
    CHECKPOINT,
    EPS_HOURS,
    is_number,
    read_state,
    settle_checkpoint,
    write_checkpoint,
)
from .evaluate import EVAL_FIELD, check_fields, compile_notice, eval_fields, play_fields, restart_clock
from .logger import FOLDER as LOG_FOLDER
from .logger import ScalarLogger, check_logger, make_logger
from .records import KwyWriter, Summary, episodes_frame, write_parquet_atomic
from .run_folder import (
    RunFolder,
    recorded_task,
    remove_run_folder,
    run_complete,
    sigterm_interrupts,
    task_fields,
    write_json_atomic,
)

EVAL_COLUMNS = ["sim_hours", "evaluation", "field", "episode", "duration", "reason"]


def evaluations_frame(rows: list[tuple]) -> pd.DataFrame:
    """evaluations.parquet: one row per frozen evaluation episode, at the training hours it was run."""
    df = pd.DataFrame(rows, columns=EVAL_COLUMNS)
    return df.astype({"sim_hours": np.float64, "evaluation": np.int64, "field": np.int64, "episode": np.int64,
                      "duration": np.int64, "reason": str})


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, AlgorithmEntry, Any]:
    """Everything that can be checked before a run folder is created."""
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=True, task=task)
    budget = cfg["budget"]
    hours, episodes = budget.get("sim_hours"), budget.get("episodes")
    if hours is None and episodes is None:
        raise ConfigError("budget: give budget.sim_hours or budget.episodes")
    _check_hours("budget.sim_hours", hours, "")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ConfigError(f"budget.episodes: {episodes!r} is not allowed; allowed: integers >= 1")
    check_logger(cfg.get("logger", "none"))
    if cfg.get("fused") is True and task.physics != "rcss":
        raise ConfigError(f"fused: true runs only the server's step (task.physics=rcss), not "
                          f"task.physics={task.physics}; leave it null (the Python path) or set it false")
    _check_hours("checkpoint_every_sim_hours", cfg["checkpoint_every_sim_hours"], None)
    _check_hours("eval_every_sim_hours", cfg.get("eval_every_sim_hours"), " or null")
    n_ev = cfg.get("eval_episodes", 100)
    if isinstance(n_ev, bool) or not isinstance(n_ev, int) or n_ev < 1:
        raise ConfigError(f"eval_episodes: {n_ev!r} is not allowed; allowed: integers >= 1")
    check_fields(cfg.get("eval_fields"), n_ev, "eval_fields")
    if isinstance(cfg["seed"], bool) or not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed: {cfg['seed']!r} is not allowed; allowed: integers >= 0")
    sharing = entry.sharing(cfg.get("agents"))
    entry.check_installed()
    if not entry.owns_loop:  # the agents' own checks (e.g. sarsa's), before a run folder exists
        entry.make_team(task, agent_cfg, 0, sharing)
    check_teammates(cfg, task, entry)
    if cfg.get("init_from") is not None:
        if not entry.transfer:
            raise ConfigError(f"init_from: {entry.name!r} has no mapping between tasks; allowed with sarsa (§15.2 S7)")
        if cfg.get("teammates") is not None:
            raise ConfigError("init_from: a transferred team and fixed teammates exclude each other; use teammates=null")
        transfer_source(cfg, task)
    return task, entry, agent_cfg


def _check_hours(name: str, v: Any, or_null: str | None) -> None:
    """``v`` is a finite number of hours > 0 (nan and inf too are refused: a budget or interval that is
    never reached), or None where ``or_null`` is not None (its words end the allowed values)."""
    if v is None and or_null is not None:
        return
    if not (is_number(v) and v > 0):
        raise ConfigError(f"{name}: {v!r} is not allowed; allowed: a finite number > 0{or_null or ''}")


def transfer_source(cfg: dict[str, Any], task: TaskSpec) -> tuple[dict[str, Any], Path | None]:
    """``init_from`` (§15.2 S7): a train run folder (its config and the folder), or <task>:<hours>: the config
    of the source run to train first (this run's config on configs/task/<task>.yaml's players and region,
    with this run's other task settings, for <hours>; folder None)."""
    spec = cfg["init_from"]
    allowed = "<task>:<hours> (e.g. 3v2:40) or a train run folder"
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"init_from: {spec!r} is not allowed; allowed: {allowed}")
    name, _, hours = spec.partition(":")
    tasks = sorted(STANDARD_TASKS)
    if hours and name in tasks:
        h = _positive_hours(hours)
        if h is None:
            raise ConfigError(f"init_from: {spec!r} is not allowed; allowed: {allowed} with hours > 0")
        n, m, size = STANDARD_TASKS[name]
        source_task = {**cfg["task"], "keepers": n, "takers": m, "length": size, "width": size}
        return _source_config(cfg, h, task=source_task), None
    folder = Path(spec)
    if not (folder / "run.json").is_file():
        raise ConfigError(f"init_from: {spec!r} is not allowed; allowed: {allowed} ({', '.join(tasks)})")
    meta = recorded_task(read_train_run(folder, "init_from"))
    if meta["algorithm"] != cfg["algorithm"]["name"]:
        raise ConfigError(f"init_from: {spec!r} trained {meta['algorithm']!r}; this run trains {cfg['algorithm']['name']!r}")
    return meta["config"], folder


def check_teammates(cfg: dict[str, Any], task: TaskSpec, entry: AlgorithmEntry) -> None:
    """``teammates`` (§15.2 S6): null; a benchmark policy; pretrained:<hours>; or a train run folder of
    this task whose saved agents load. Only a protocol learner with independent keepers trains beside them."""
    spec = cfg.get("teammates")
    if spec is None:
        return
    policies = ", ".join(registry.benchmark_policies())
    allowed = f"null, a benchmark policy ({policies}), {PRETRAINED}<hours>, or a train run folder"
    if not isinstance(spec, str) or not spec:
        raise ConfigError(f"teammates: {spec!r} is not allowed; allowed: {allowed}")
    if entry.owns_loop:
        raise ConfigError(f"teammates: {entry.name!r} trains inside its framework; fixed teammates need a protocol "
                          "learner (sarsa or a plugin)")
    if entry.sharing(cfg.get("agents")) == "shared":
        raise ConfigError("agents: shared weights and fixed teammates exclude each other; use agents=independent")
    if spec.startswith(PRETRAINED):
        if _positive_hours(spec[len(PRETRAINED):]) is None:
            raise ConfigError(f"teammates: {spec!r} is not allowed; allowed: {PRETRAINED}<hours> with hours > 0")
        return
    if spec in registry.load_all():
        if registry.get(spec).learner:
            raise ConfigError(f"teammates: {spec!r} learns; allowed: {allowed}")
        return
    if not (Path(spec) / "run.json").is_file():
        raise ConfigError(f"teammates: {spec!r} is not allowed; allowed: {allowed}")
    source_task = load_agents(Path(spec))[0]
    if source_task.name != task.name:
        raise ConfigError(f"teammates: {spec!r} was trained on {source_task.name}; this run is {task.name}")


def make_run_team(cfg: dict[str, Any], task: TaskSpec, entry: AlgorithmEntry, agent_cfg: Any,
                  out: Path) -> tuple[list, int, dict[str, str]]:
    """The keepers of a protocol run: its learners (all keepers, or keeper 1 with ``teammates``) then the
    fixed teammates; returns (agents, number of learners, labels of run.json: ``teammates`` and ``init``,
    where set). With init_from the learners start from another run's (transfer_into). With pretrained:<hours> the
    teammates are trained first into out/teammates/ (a complete train run folder: every keeper learning,
    the same config and seed), unless that folder holds a complete run already (a resumed run)."""
    seed = int(cfg["seed"])
    agents = entry.make_team(task, agent_cfg, seed, entry.sharing(cfg.get("agents")))
    if cfg.get("init_from") is not None:
        return agents, len(agents), {"init": transfer_into(agents, cfg, task, out)}
    spec = cfg.get("teammates")
    if spec is None:
        return agents, len(agents), {}
    if spec.startswith(PRETRAINED):  # trained first into out/teammates/, where fixed_teammates finds it
        _nested_run(_source_config(cfg, float(spec[len(PRETRAINED):])), out / "teammates")
    teammates, label = fixed_teammates(cfg, task, out)
    return agents[:1] + teammates[1:], 1, {"teammates": label}


def transfer_into(agents: list, cfg: dict[str, Any], task: TaskSpec, out: Path) -> str:
    """Initialise ``agents`` from the learners of ``init_from`` (§15.2 S7; a <task>:<hours> source is trained
    first into out/source/, unless that holds a complete run; agents.transfer_from_run). Returns the label
    of the source."""
    source_cfg, folder = transfer_source(cfg, task)
    if folder is None:
        _nested_run(source_cfg, out / "source")
    return transfer_from_run(agents, task, init_source(cfg, out))


def _positive_hours(text: str) -> float | None:
    """``text`` as a finite number of hours > 0, else None."""
    try:
        h = float(text)
    except ValueError:
        return None
    return h if h > 0 and math.isfinite(h) else None


def _source_config(cfg: dict[str, Any], hours: float, **changes: Any) -> dict[str, Any]:
    """The config of a run that another run trains first (pretrained teammates, a transfer source): this
    run's config, every keeper learning from scratch for ``hours``, with ``changes``."""
    return {**cfg, "teammates": None, "init_from": None, "resume": None,
            "budget": {"sim_hours": hours, "episodes": None}, **changes}


def _nested_run(cfg: dict[str, Any], folder: Path) -> Path:
    """``folder`` holding the complete train run of ``cfg``: trained now unless it is there already (a
    resumed run); one that was cut off starts again."""
    if not run_complete(folder):
        remove_run_folder(folder)
        run_train({**cfg, "out": str(folder)})
    return folder


class Records:
    """The episodes of a train run as they end: a .kwy line each, the episodes.parquet rows and the
    progress bar. Episodes are numbered 1, 2, ... and timed on the run's own clock (cycles so far), which
    is the field's clock for a learner on one field (episodes follow each other without a gap, §3.2)."""

    def __init__(self, kwy: KwyWriter, bar: tqdm, rows: list[tuple] | None = None, cycles: int = 0,
                 wall_before: float = 0.0, logger: ScalarLogger | None = None,
                 on_evaluation: Callable[[float, float], bool] | None = None) -> None:
        self.kwy, self.bar = kwy, bar
        # called with (sim_hours, mean seconds) after every frozen evaluation; True stops the run there
        # (keepaway-bench optimize's pruner), and stopped_at records the hours
        self.on_evaluation = on_evaluation
        self.stopped_at: float | None = None
        self.rows: list[tuple] = rows if rows is not None else []  # episodes_frame rows
        self.cycles = cycles
        self.t0 = time.time() - wall_before
        self.timed = False  # the bar's clock restarted (restart_clock)
        self.logger = logger if logger is not None else ScalarLogger()  # live curves (logger.py)
        self._window = sum(r[3] for r in self.rows[-WINDOW:])  # cycles of the last WINDOW episodes

    @property
    def sim_hours(self) -> float:
        return self.cycles / CYCLES_PER_HOUR

    @property
    def wall_s(self) -> float:
        return time.time() - self.t0

    def add(self, ep: Episode) -> None:
        number, start = len(self.rows) + 1, self.cycles
        self.cycles += ep.duration
        self.kwy.write(number, start, self.cycles, ep.reason)
        self.rows.append((number, start, self.cycles, ep.duration, ep.reason, self.sim_hours, self.wall_s))
        self._window += ep.duration - (self.rows[-WINDOW - 1][3] if len(self.rows) > WINDOW else 0)
        if self.logger.active:
            self.logger.scalar("episode/duration_s", ep.duration / CYCLES_PER_SECOND, number)
            self.logger.scalar("episode/window_mean_s", self.window_mean_s, number)
            self.logger.scalar("time/sim_hours", self.sim_hours, number)
            if number % 50 == 0:
                self.logger.scalar("time/cycles_per_s", self.cycles / max(self.wall_s, 1e-9), number)
        if not self.timed:  # the first episode of this session: the kernels are compiled
            restart_clock(self.bar)
            self.timed = True
        total = self.bar.total  # the budget's hours; the last episode ends past them
        self.bar.update((min(self.sim_hours, total) if total else self.sim_hours) - self.bar.n)
        if len(self.rows) % 50 == 0:
            self.bar.set_postfix(episodes=len(self.rows), window_mean_s=f"{self.window_mean_s:.2f}",
                                 cyc_s=f"{self.cycles / max(self.wall_s, 1e-9):,.0f}")


    @property
    def window_mean_s(self) -> float:
        """Mean duration (s) of the last WINDOW episodes (§14.2), from a running sum."""
        return self._window / max(min(len(self.rows), WINDOW), 1) / CYCLES_PER_SECOND

    def log_evaluation(self, eps: list[Episode]) -> None:
        """A frozen evaluation's mean episode duration, at the episodes trained so far; the run stops
        after it when ``on_evaluation`` says so."""
        if not eps:
            return
        mean_s = float(np.mean([e.duration for e in eps])) / CYCLES_PER_SECOND
        if self.logger.active:
            self.logger.scalar("eval/mean_s", mean_s, len(self.rows))
        if self.on_evaluation is not None and self.on_evaluation(self.sim_hours, mean_s):
            self.stopped_at = self.sim_hours


def due(hours: float, point: float) -> bool:
    """``point`` (a checkpoint or evaluation hour: a sum of intervals, 5 + 5 or 0.1 + 0.1 + 0.1) is reached
    at ``hours``, up to the float rounding of the sum."""
    return hours >= point - EPS_HOURS


def budget_spent(cfg: dict[str, Any], records: Records) -> bool:
    """The first of budget.sim_hours and budget.episodes reached (§15.1 budgets)."""
    b = cfg["budget"]
    return ((b.get("sim_hours") is not None and records.sim_hours >= b["sim_hours"])
            or (b.get("episodes") is not None and len(records.rows) >= b["episodes"]))


def records_arrays(rows: list[tuple], eval_rows: list[tuple]) -> dict[str, np.ndarray]:
    """A checkpoint's copy of the run's records: the episodes_frame and evaluations_frame columns as
    arrays (``rows_<column>``, ``eval_<column>``); records_from reads them back."""
    df, ev = episodes_frame(rows), evaluations_frame(eval_rows)
    return {**{f"rows_{c}": df[c].to_numpy() for c in df.columns if c != "reason"},
            "rows_reason": df["reason"].to_numpy().astype("U1"),
            **{f"eval_{c}": ev[c].to_numpy() for c in ev.columns if c != "reason"},
            "eval_reason": ev["reason"].to_numpy().astype("U1")}


def records_from(f: Any) -> tuple[list[tuple], list[tuple]]:
    """The episode rows and evaluation rows of a checkpoint's arrays (records_arrays; KeyError if one
    is missing)."""
    cols = [f[f"rows_{c}"] for c in ("episode", "start", "end", "duration", "reason", "sim_hours", "wall_s")]
    rows = [(int(a), int(b), int(c), int(d), str(e), float(h), float(t)) for a, b, c, d, e, h, t in zip(*cols)]
    if "eval_field" not in f:  # a checkpoint of a run made before evaluations had fields: one
        ecols = [f[f"eval_{c}"] if c != "field" else np.zeros_like(f["eval_episode"]) for c in EVAL_COLUMNS]
    else:
        ecols = [f[f"eval_{c}"] for c in EVAL_COLUMNS]
    eval_rows = [(float(h), int(i), int(b), int(n), int(d), str(r)) for h, i, b, n, d, r in zip(*ecols)]
    return rows, eval_rows


def check_records(ck: Path, state: dict[str, Any], rows: list[tuple], source: str) -> None:
    """state.json's episodes and cycles agree with the episode rows read from ``source`` (a one-line
    ConfigError otherwise)."""
    if len(rows) != state["episodes"]:
        raise ConfigError(f"resume: {ck / 'state.json'}: episodes: {state['episodes']} is not allowed; "
                          f"allowed: {len(rows)} (the episodes in {source})")
    end = rows[-1][2] if rows else 0
    if state["cycles"] != end:
        raise ConfigError(f"resume: {ck / 'state.json'}: cycles: {state['cycles']} is not allowed; "
                          f"allowed: {end} (where the last episode in {source} ends)")


class Schedule:
    """When a run evaluates and checkpoints, the same for every learner (Trainer.run, Session.step): at
    episode ends, a frozen evaluation every ``eval_every_sim_hours`` (also at a budget's last episode) and
    a checkpoint every ``checkpoint_every_sim_hours``, until the budget is spent."""

    def __init__(self, cfg: dict[str, Any]) -> None:
        self.cfg = cfg
        self.next_checkpoint = float(cfg["checkpoint_every_sim_hours"])
        ev = cfg.get("eval_every_sim_hours")
        self.next_eval = float(ev) if ev is not None else np.inf

    def run_due(self, hours: float, records: Records, evaluate: Callable[[], None],
                checkpoint: Callable[[], None]) -> bool:
        """At an episode end (Trainer) or an env step (Session), run what is due at ``hours``
        (``checkpoint`` sees the next checkpoint hour already moved on: the state a resume goes on from);
        False once the budget is spent or the records' ``on_evaluation`` stopped the run."""
        if due(hours, self.next_eval):
            evaluate()
            self.next_eval += float(self.cfg["eval_every_sim_hours"])
            if records.stopped_at is not None:
                return False
        if budget_spent(self.cfg, records):
            return False
        if due(hours, self.next_checkpoint):
            self.next_checkpoint += float(self.cfg["checkpoint_every_sim_hours"])
            checkpoint()
        return True

    def state(self) -> dict[str, Any]:
        """state.json's next_checkpoint and next_eval (null: no evaluations)."""
        return {"next_checkpoint": self.next_checkpoint,
                "next_eval": self.next_eval if np.isfinite(self.next_eval) else None}

    def restore(self, state: dict[str, Any]) -> None:
        """The points of a checked state.json (checkpoint.read_state)."""
        self.next_checkpoint = float(state["next_checkpoint"])
        self.next_eval = float(state["next_eval"]) if state["next_eval"] is not None else np.inf


def evaluate_agents(task: TaskSpec, seed: int, agents: list, episodes: int, fields: int) -> list[Episode]:
    """``episodes`` frozen episodes of per-keeper ``agents`` on ``fields`` evaluation fields of ``seed``
    (fields EVAL_FIELD.. : the same episodes' random streams at every call, apart from every training
    field), field after field (``evaluate.play_fields``); each Episode's ``field`` is its field (0-based)."""
    per_field = play_fields(task, seed, episodes, fields, first_field=EVAL_FIELD, team=agents)
    return [ep for eps in per_field for ep in eps]


class Trainer:
    """One training run on one field: the game, one agent per keeper, and the episode records."""

    def __init__(self, cfg: dict[str, Any], out: Path) -> None:
        self.cfg = cfg
        self.task, self.entry, agent_cfg = validate(cfg)
        self.out = out
        seed = int(cfg["seed"])
        self.agents, n_learners, self.labels = make_run_team(cfg, self.task, self.entry, agent_cfg, out)
        self.learners = self.agents[:n_learners]  # saved, loaded and switched for evaluations; the rest are fixed
        self.game = Game(self.task, seed)
        self.rows: list[tuple] = []  # episodes_frame rows (restored from a checkpoint, then Records')
        self.cycles = 0
        self.wall_before = 0.0  # wall seconds of earlier sessions of a resumed run
        self.schedule = Schedule(cfg)
        self.eval_rows: list[tuple] = []  # EVAL_COLUMNS rows
        self.records: Records | None = None  # the running session's (run), which logs the evaluations
        self.on_evaluation: Callable[[float, float], bool] | None = None  # Records' stop hook (run_train)
        self.stopped_at: float | None = None  # the hours the hook stopped the run at

    @property
    def sim_hours(self) -> float:
        return self.cycles / CYCLES_PER_HOUR

    @property
    def decisions(self) -> int:
        return self.game.decisions

    def run(self, kwy: KwyWriter, bar: tqdm) -> None:
        """Play and learn until the budget is spent; the fused path when the learner has one and
        ``fused`` is on (same episodes and weights, no Python call per decision)."""
        rec = Records(kwy, bar, self.rows, self.cycles, self.wall_before,
                      make_logger(self.cfg.get("logger", "none"), self.out), self.on_evaluation)
        self.records = rec

        def checkpoint() -> None:
            self.wall_before = rec.wall_s
            self.checkpoint()

        def on_episode(ep: Episode) -> bool:
            """Record one ended episode; False when the run stops. Checkpoints and evaluations fall on
            episode ends; an evaluation due at the last one (a budget that ends on one) is run."""
            rec.add(ep)
            self.cycles = rec.cycles
            return self.schedule.run_due(self.sim_hours, rec, self.evaluate, checkpoint)

        try:
            if not budget_spent(self.cfg, rec):
                if self.cfg.get("fused") is not False and self._fusable():
                    self._run_fused(on_episode)
                else:
                    self.game.run([self.agents], POLICY_EXTERNAL, on_episode)
        finally:
            rec.logger.close()
        self.wall_before = rec.wall_s
        self.stopped_at = rec.stopped_at

    def _fusable(self) -> bool:
        """The fused loop runs keepers of one Sarsa input set and tiling (frozen teammates of the same
        config included); other teams take the generic path."""
        if not self.entry.fused or self.task.physics != "rcss":  # pymunk steps in Python (sim/pymunk_physics.py)
            return False
        a0 = self.agents[0]
        return all(type(a) is type(a0) and np.array_equal(a.inputs, a0.inputs) and np.array_equal(a.widths, a0.widths)
                   and a.config.tilings == a0.config.tilings for a in self.agents)

    def _run_fused(self, on_episode: Any) -> None:
        from ..algorithms.sarsa.fused import share_storage, train_fused

        stacked = share_storage(self.agents)
        budget = self.cfg["budget"]
        while True:
            stop = min(self.schedule.next_checkpoint, self.schedule.next_eval,  # at or before the first episode on_episode stops at
                       budget["sim_hours"] if budget.get("sim_hours") is not None else np.inf) - EPS_HOURS
            left = budget["episodes"] - len(self.rows) if budget.get("episodes") is not None else 4096
            for ep in train_fused(self.game, self.agents, stacked, self.cycles, stop, min(left, 4096)):
                if not on_episode(ep):
                    return

    def evaluate(self) -> None:
        """A frozen evaluation (§12.2 evaluation mode: greedy, no updates) of the current learners on
        fixed evaluation fields (the same episodes' random streams at every evaluation, apart from the
        training field's). Every learner is saved before and loaded back after (with its exploration
        stream), so training goes on exactly as without the evaluation."""
        with tempfile.TemporaryDirectory() as tmp:
            files = [Path(tmp) / f"keeper_{k + 1}.npz" for k in range(len(self.learners))]
            for a, f in zip(self.learners, files):
                a.save(f)
                a.set_learning(False)
            eps = evaluate_agents(self.task, int(self.cfg["seed"]), self.agents, int(self.cfg.get("eval_episodes", 100)),
                                  eval_fields(self.cfg))
            for a, f in zip(self.learners, files):
                a.load(f)
        add_evaluation(self.eval_rows, self.sim_hours, eps)
        if self.records is not None:
            self.records.log_evaluation(eps)

    # -- checkpoints --------------------------------------------------------------------------
    def checkpoint(self) -> None:
        """Write checkpoint/ atomically: every keeper's learner, the simulator, the records."""
        write_checkpoint(self.out, self._fill_checkpoint)

    def _fill_checkpoint(self, tmp: Path) -> None:
        for k, agent in enumerate(self.learners):
            agent.save(tmp / f"keeper_{k + 1}.npz")
        np.savez(tmp / "game.npz", **self.game.state_arrays(), **records_arrays(self.rows, self.eval_rows))
        write_json_atomic(tmp / "state.json", {"task": self.task.name, "episodes": len(self.rows),
                                               "cycles": self.cycles, "decisions": self.game.decisions,
                                               "wall_s": self.wall_before, **self.schedule.state(),
                                               "config": self.cfg})

    def restore(self) -> None:
        """Load checkpoint/ of self.out (written by checkpoint() for the same config), after
        settle_checkpoint has brought back the newest complete one of a write that was killed."""
        settle_checkpoint(self.out)
        ck = self.out / CHECKPOINT
        state = read_state(ck, "resume", self.task.name, self.cfg)
        try:
            for k, agent in enumerate(self.learners):
                agent.load(ck / f"keeper_{k + 1}.npz")
            with np.load(ck / "game.npz", allow_pickle=False) as f:
                self.game.load_state(f)
                self.rows, self.eval_rows = records_from(f)
        except ConfigError:
            raise
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as e:  # JSONDecodeError is a ValueError
            raise ConfigError(f"resume: the checkpoint in {ck} is missing or corrupt ({type(e).__name__}: {e})") from None
        check_records(ck, state, self.rows, "game.npz")
        self.cycles = state["cycles"]
        self.game.decisions = state["decisions"]
        self.wall_before = float(state["wall_s"])
        self.schedule.restore(state)


class FrameworkTrainer:
    """A training run of a framework learner (SB3, TorchRL): its ``learn`` drives an env and a Session.
    The same interface as :class:`Trainer` for run_train, resume included: a checkpoint holds the
    learner's whole training state (its TrainState: networks, optimiser, replay buffer, env and field
    states, random streams), taken at the first safe point of its loop after the checkpoint is due."""

    def __init__(self, cfg: dict[str, Any], out: Path) -> None:
        self.cfg = cfg
        self.task, self.entry, self.agent_cfg = validate(cfg)
        self.out = out
        self.session: Session | None = None
        self.learner: Any = None
        self.labels: dict[str, str] = {}  # run.json's teammates / init labels: a framework learner has neither
        self.rows: list[tuple] = []
        self.eval_rows: list[tuple] = []
        self.cycles = 0
        self.wall_before = 0.0
        self.decisions_before = 0
        self.schedule = Schedule(cfg)
        self.resume_state: Any = None  # the TrainState a resumed run goes on from
        self.on_evaluation: Callable[[float, float], bool] | None = None  # as Trainer's
        self.stopped_at: float | None = None

    @property
    def sim_hours(self) -> float:
        return self.cycles / CYCLES_PER_HOUR

    @property
    def decisions(self) -> int:
        return self.session.decisions if self.session is not None else self.decisions_before

    def run(self, kwy: KwyWriter, bar: tqdm) -> None:
        records = Records(kwy, bar, self.rows, self.cycles, self.wall_before,
                          make_logger(self.cfg.get("logger", "none"), self.out), self.on_evaluation)
        self.session = Session(self.cfg, self.task, self.out, records, self.schedule, self.eval_rows,
                               self.decisions_before, self.resume_state)
        try:
            with torch_threads(self.entry):
                self.learner = self.entry.agent_cls.learn(self.task, self.agent_cfg, int(self.cfg["seed"]), self.session)
        finally:
            records.logger.close()
        self.cycles = records.cycles
        self.wall_before = records.wall_s
        self.stopped_at = records.stopped_at

    def checkpoint(self) -> None:
        """The final checkpoint: the trained agent (a finished run is not resumed)."""
        self.session.save(self.learner)

    def restore(self) -> None:
        """Load checkpoint/ of self.out: the records, the schedule and the learner's TrainState (a
        checkpoint without one, the run's final one or one written before resume existed, is refused)."""
        from ..algorithms.common import TRAIN_META, TrainState

        settle_checkpoint(self.out)
        ck = self.out / CHECKPOINT
        state = read_state(ck, "resume", self.task.name, self.cfg)
        if not (ck / TRAIN_META).exists():
            raise ConfigError(f"resume: {ck} holds the trained agent only, no training state to go on from "
                              f"({TRAIN_META} is missing); start a new run")
        try:
            with np.load(ck / RECORDS, allow_pickle=False) as f:
                self.rows, self.eval_rows = records_from(f)
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as e:
            raise ConfigError(f"resume: the checkpoint in {ck} is missing or corrupt ({type(e).__name__}: {e})") from None
        check_records(ck, state, self.rows, RECORDS)
        self.resume_state = TrainState.load(ck, self.entry.name)
        self.cycles = state["cycles"]
        self.decisions_before = state["decisions"]
        self.wall_before = float(state["wall_s"])
        self.schedule.restore(state)


RECORDS = "records.npz"  # a framework learner's checkpoint: the run's episode and evaluation rows


class Session:
    """What a framework learner's own training loop sees of the run (``learn`` in algorithms/base.py).

    Pass :meth:`record` as the env's ``on_episode_end`` so every episode the env plays is in the run
    folder, and call :meth:`step` after every env step with the number of decisions it carried (the
    fields of a vector env): it runs the frozen evaluations that are due and returns False once the budget
    is spent (then stop training). Call :meth:`safe_point` where the loop's state is whole (between
    rollouts or collected batches): it writes the checkpoint that fell due since. A resumed run's learner
    first builds everything as a new run does, then restores :attr:`resume_state` (None in a new run)."""

    def __init__(self, cfg: dict[str, Any], task: TaskSpec, out: Path, records: Records,
                 schedule: Schedule | None = None, eval_rows: list[tuple] | None = None, decisions: int = 0,
                 resume_state: Any = None) -> None:
        self.cfg, self.task, self.out, self.records = cfg, task, out, records
        self.seed = int(cfg["seed"])
        self.schedule = schedule if schedule is not None else Schedule(cfg)
        self.eval_rows: list[tuple] = eval_rows if eval_rows is not None else []
        self.decisions = decisions
        self.resume_state = resume_state
        self.sharing = registry.get(cfg["algorithm"]["name"]).sharing(cfg.get("agents"))  # agents=: one policy or n
        self.learner: Any = None  # the learner of the last step, which evaluations take
        self.checkpoint_due = False

    @property
    def sim_hours(self) -> float:
        return self.records.sim_hours

    def record(self, ep: Episode) -> None:
        """Record one ended episode (episodes after the budget is spent are not part of the run)."""
        if not budget_spent(self.cfg, self.records):
            self.records.add(ep)

    def step(self, learner: Any, decisions: int = 1) -> bool:
        self.decisions += decisions
        self.learner = learner
        return self.schedule.run_due(self.sim_hours, self.records, self._evaluate, self._checkpoint_due)

    def _evaluate(self) -> None:
        n_eps = int(self.cfg.get("eval_episodes", 100))
        eps = evaluate_agents(self.task, self.seed, self.learner.agents(), n_eps, eval_fields(self.cfg))
        add_evaluation(self.eval_rows, self.sim_hours, eps)
        self.records.log_evaluation(eps)

    def log_scalar(self, tag: str, value: float) -> None:
        """One of the learner's own training scalars (``train/<name>``), at the decisions so far (logger.py)."""
        self.records.logger.scalar(tag, value, self.decisions)

    @property
    def logging(self) -> bool:
        """Whether scalars go anywhere (logger=tensorboard): a learner skips computing them otherwise."""
        return self.records.logger.active

    @property
    def log_folder(self) -> Path:
        """Where logger=tensorboard writes (a learner's own logger, SB3's, writes there too)."""
        return self.out / LOG_FOLDER

    def _checkpoint_due(self) -> None:
        self.checkpoint_due = True

    def safe_point(self, learner: Any, train_state: Callable[[], Any]) -> None:
        """Write the checkpoint that is due, if one is: the agent, ``train_state()`` (a TrainState) and
        the records, which a resume goes on from."""
        if not self.checkpoint_due:
            return
        self.checkpoint_due = False
        state = train_state()

        def fill(tmp: Path) -> None:
            self._fill(tmp, learner)
            state.save(tmp)
            np.savez(tmp / RECORDS, **records_arrays(self.records.rows, self.eval_rows))
        write_checkpoint(self.out, fill)

    def save(self, learner: Any) -> None:
        """checkpoint/ of the finished run: the learner's own files (``learner.save(folder)``) and state.json."""
        write_checkpoint(self.out, lambda tmp: self._fill(tmp, learner))

    def _fill(self, tmp: Path, learner: Any) -> None:
        learner.save(tmp)
        write_json_atomic(tmp / "state.json", {"task": self.task.name, "episodes": len(self.records.rows),
                                               "cycles": self.records.cycles, "decisions": self.decisions,
                                               "wall_s": self.records.wall_s, **self.schedule.state(),
                                               "config": self.cfg})


def add_evaluation(eval_rows: list[tuple], sim_hours: float, eps: list[Episode]) -> None:
    """Append one frozen evaluation's episodes (EVAL_COLUMNS rows), numbered after the previous one."""
    number = 1 + (eval_rows[-1][1] if eval_rows else 0)
    eval_rows += [(sim_hours, number, ep.field, ep.number, ep.duration, ep.reason) for ep in eps]


def write_curve(df: Any, path: Path, title: str, evals: Any = None) -> None:
    """curve.png: the §14.2 learning curve of this run, with the frozen evaluations' means if any."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y = learning_curve(df["duration"].to_numpy())
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    ax.plot(x, y, label="training episodes")
    if evals is not None and len(evals):
        g = evals.groupby("evaluation").agg(h=("sim_hours", "first"), d=("duration", "mean"))
        n = evals.groupby("evaluation").size().iloc[0]
        ax.plot(g["h"], g["d"] / CYCLES_PER_SECOND, "o-", label=f"frozen evaluation ({n} episodes)")
        ax.legend(fontsize=8)
    ax.set_xlabel("simulated hours")
    ax.set_ylabel(f"mean episode duration (s), window {min(WINDOW, len(df))}")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    write_atomic(path, fig.savefig, suffix=".tmp.png")  # savefig reads the format from the extension
    plt.close(fig)


def default_out(task: TaskSpec, name: str) -> Path:
    return Path("outputs") / "train" / task.task_id / name / time.strftime("%Y-%m-%d_%H-%M-%S")


def resume_run(out: Path) -> tuple[RunFolder, Trainer | FrameworkTrainer, KwyWriter]:
    """The locked run folder, the restored trainer and the .kwy writer of a run that goes on. run.json
    records the resume only once everything is checked: a refused resume leaves it as it was."""
    meta = read_train_run(out, "resume")
    try:
        entry = registry.get(meta.get("algorithm", ""))
    except KeyError as e:
        raise ConfigError(f"resume: {e.args[0]}") from None
    run = RunFolder.reopen(out)
    try:
        trainer = (FrameworkTrainer if entry.owns_loop else Trainer)(run.meta["config"], out)
        trainer.restore()
        try:
            kwy = KwyWriter(out / "episodes.kwy", trainer.task, keep_episodes=len(trainer.rows))
        except (OSError, ValueError) as e:
            raise ConfigError(f"resume: {e}") from None
    except BaseException:
        run.release()
        raise
    # a run started before run.json had env_version (package 0.1.0) ran version 0, as its task says
    run.meta.setdefault("env_version", env_version(trainer.task))
    run.resumed()
    return run, trainer, kwy


@sigterm_interrupts()
def run_train(cfg: dict[str, Any], on_evaluation: Callable[[float, float], bool] | None = None) -> tuple[Path, Summary]:
    """Train (or, with cfg['resume'], continue) and write the run folder, locked while this runs.

    ``on_evaluation(sim_hours, mean_s)``, called after each frozen evaluation, may stop the run there
    by returning True (keepaway-bench optimize's pruner): run.json's status is then ``pruned``, with
    ``pruned_at_sim_hours``."""
    progress = bool(cfg.get("progress", True))  # a resumed run's own config keeps the value it started with
    resume = cfg.get("resume")
    if resume:
        out = Path(resume)
        compile_notice(progress, ["engine._reset_all"])
        run, trainer, kwy = resume_run(out)
        cfg = trainer.cfg
    else:
        task, entry, _ = validate(cfg)
        out = Path(cfg["out"]) if cfg.get("out") else default_out(task, entry.name)
        cfg = {**cfg, "out": str(out)}
        run = RunFolder(out, {"command": "train", "config": cfg, **task_fields(task),
                              "algorithm": entry.name, "seed": cfg["seed"]})
        fused = (entry.fused and cfg.get("fused") is not False and cfg.get("teammates") is None
                 and cfg["task"].get("physics", "rcss") == "rcss")
        compile_notice(progress, ["engine._reset_all"] + (["fused._run"] if fused else []))
    with run.guard():
        if not resume:  # with teammates=pretrained:<hours> this trains the teammates first
            trainer = FrameworkTrainer(cfg, out) if entry.owns_loop else Trainer(cfg, out)
            kwy = KwyWriter(out / "episodes.kwy", trainer.task)
        trainer.on_evaluation = on_evaluation
        total = cfg["budget"].get("sim_hours")
        bar = tqdm(total=total, initial=trainer.sim_hours if total else 0, unit="sim h",
                   desc=f"train {trainer.entry.name} {trainer.task.name}", disable=not progress, file=sys.stderr,
                   dynamic_ncols=True, bar_format="{l_bar}{bar}| {n:.2f}/{total_fmt} sim h [{elapsed}{postfix}]")
        try:
            trainer.run(kwy, bar)
        finally:
            bar.close()
            kwy.close()
        df = episodes_frame(trainer.rows)
        write_parquet_atomic(df, out / "episodes.parquet")
        evals = evaluations_frame(trainer.eval_rows)
        if len(evals):
            write_parquet_atomic(evals, out / "evaluations.parquet")
        write_curve(df, out / "curve.png", f"{trainer.entry.name} on {trainer.task.name}, seed {cfg['seed']}", evals)
        trainer.checkpoint()
        last = df.iloc[-WINDOW:]
        s = Summary.of(trainer.task.name, last["duration"].to_numpy(), last["reason"].to_numpy())
        last_eval = None
        if len(evals):  # the last frozen evaluation: its summary at the training hours it was run
            e = evals[evals["evaluation"] == evals["evaluation"].max()]
            es = Summary.of(trainer.task.name, e["duration"].to_numpy(), e["reason"].to_numpy(), e["field"].to_numpy())
            last_eval = {**dataclasses.asdict(es), "sim_hours": float(e["sim_hours"].iloc[0]),
                         "eval_sim_hours": es.sim_hours}  # (the summary's own sim_hours had hidden the first)
        pruned = {} if trainer.stopped_at is None else {"pruned_at_sim_hours": trainer.stopped_at}
        run.finish("complete" if trainer.stopped_at is None else "pruned", **pruned,
                   summary_last_window=dataclasses.asdict(s), episodes=len(df), cycles=trainer.cycles,
                   last_evaluation=last_eval, **trainer.labels,
                   sim_hours=trainer.sim_hours, cycles_per_s=round(trainer.cycles / max(trainer.wall_before, 1e-9), 1),
                   decisions=trainer.decisions,
                   decisions_per_s=round(trainer.decisions / max(trainer.wall_before, 1e-9), 1))
    return out, s
