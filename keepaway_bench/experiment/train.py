"""`keepaway-bench train`: train one learner per keeper for a budget of simulated hours (DESIGN.md §5).

    keepaway-bench train task=3v2 algorithm=sarsa budget.sim_hours=40 seed=0
    keepaway-bench train resume=outputs/train/3v2-20x20/sarsa/<time>

The run folder holds run.json, episodes.kwy (flushed per episode), episodes.parquet, curve.png (the
learning curve of spec §14.2) and checkpoint/ (every keeper's learner, the simulator and the
bookkeeping, written atomically every ``checkpoint_every_sim_hours``, at an episode end). A resumed run
continues exactly as the uninterrupted run would have: same seed, same episodes.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm import tqdm

from ..algorithms import base
from ..analysis.curves import CYCLES_PER_HOUR, WINDOW, learning_curve
from ..algorithms.baselines import POLICY_EXTERNAL
from ..game import Episode, Game
from ..task import ConfigError, TaskSpec
from .evaluate import Summary, resolve_algorithm
from .records import KwyWriter, episodes_frame, write_parquet_atomic
from .run_folder import RunFolder, write_json_atomic

EVAL_FIELD = 2**30  # field index of the evaluation episodes (seeded apart from the training field, §2.3)
EVAL_COLUMNS = ["sim_hours", "evaluation", "episode", "duration", "reason"]


def evaluations_frame(rows: list[tuple]) -> pd.DataFrame:
    """evaluations.parquet: one row per frozen evaluation episode, at the training hours it was run."""
    df = pd.DataFrame(rows, columns=EVAL_COLUMNS)
    return df.astype({"sim_hours": np.float64, "evaluation": np.int64, "episode": np.int64, "duration": np.int64,
                      "reason": str})
_GAME_ARRAYS = ("t_dec", "t_team", "pending")
_WORLD_ARRAYS = ("players", "ball", "fi", "ff", "kbook", "mem", "rng", "decide", "obs", "actions", "bpl", "bball",
                 "bage", "kpred", "msg", "seen", "phase")


def validate(cfg: dict[str, Any]) -> tuple[TaskSpec, base.AlgorithmEntry, Any]:
    """Everything that can be checked before a run folder is created."""
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=True)
    budget = cfg["budget"]
    hours, episodes = budget.get("sim_hours"), budget.get("episodes")
    if hours is None and episodes is None:
        raise ConfigError("budget: give budget.sim_hours or budget.episodes")
    if hours is not None and (isinstance(hours, bool) or not isinstance(hours, (int, float)) or hours <= 0):
        raise ConfigError(f"budget.sim_hours: {hours!r} is not allowed; allowed: a number > 0")
    if episodes is not None and (isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1):
        raise ConfigError(f"budget.episodes: {episodes!r} is not allowed; allowed: integers >= 1")
    every = cfg["checkpoint_every_sim_hours"]
    if isinstance(every, bool) or not isinstance(every, (int, float)) or every <= 0:
        raise ConfigError(f"checkpoint_every_sim_hours: {every!r} is not allowed; allowed: a number > 0")
    ev = cfg.get("eval_every_sim_hours")
    if ev is not None and (isinstance(ev, bool) or not isinstance(ev, (int, float)) or ev <= 0):
        raise ConfigError(f"eval_every_sim_hours: {ev!r} is not allowed; allowed: a number > 0 or null")
    n_ev = cfg.get("eval_episodes", 100)
    if isinstance(n_ev, bool) or not isinstance(n_ev, int) or n_ev < 1:
        raise ConfigError(f"eval_episodes: {n_ev!r} is not allowed; allowed: integers >= 1")
    if isinstance(cfg["seed"], bool) or not isinstance(cfg["seed"], int) or cfg["seed"] < 0:
        raise ConfigError(f"seed: {cfg['seed']!r} is not allowed; allowed: integers >= 0")
    return task, entry, agent_cfg


class Trainer:
    """One training run on one field: the game, one agent per keeper, and the episode records."""

    def __init__(self, cfg: dict[str, Any], out: Path) -> None:
        self.cfg = cfg
        self.task, self.entry, agent_cfg = validate(cfg)
        self.out = out
        seed = int(cfg["seed"])
        n, m = self.task.keepers, self.task.takers
        seeds = [seed * 1000 + k for k in range(n)]
        cls = self.entry.agent_cls
        self.agents = (cls.team(n, m, agent_cfg, seeds) if hasattr(cls, "team")
                       else [cls(n, m, agent_cfg, seed=s) for s in seeds])
        self.game = Game(self.task, seed)
        self.rows: list[tuple] = []  # episodes_frame rows
        self.cycles = 0
        self.wall_before = 0.0  # wall seconds of earlier sessions of a resumed run
        self.next_checkpoint = float(cfg["checkpoint_every_sim_hours"])
        ev = cfg.get("eval_every_sim_hours")
        self.next_eval = float(ev) if ev is not None else np.inf
        self.eval_rows: list[tuple] = []  # EVAL_COLUMNS rows

    @property
    def sim_hours(self) -> float:
        return self.cycles / CYCLES_PER_HOUR

    def done(self) -> bool:
        b = self.cfg["budget"]
        return ((b.get("sim_hours") is not None and self.sim_hours >= b["sim_hours"])
                or (b.get("episodes") is not None and len(self.rows) >= b["episodes"]))

    def run(self, kwy: KwyWriter, bar: tqdm) -> None:
        """Play and learn until the budget is spent; the fused path when the learner has one and
        ``fused`` is on (same episodes and weights, no Python call per decision)."""
        t0 = time.time() - self.wall_before

        def on_episode(ep: Episode) -> bool:
            """Record one ended episode; False when the run stops. Checkpoints fall on episode ends."""
            self.cycles += ep.duration
            kwy.write(ep.number, ep.start, ep.end, ep.reason)
            self.rows.append((ep.number, ep.start, ep.end, ep.duration, ep.reason, self.sim_hours, time.time() - t0))
            bar.update(ep.duration / CYCLES_PER_HOUR)
            if len(self.rows) % 50 == 0:
                d = np.array([r[3] for r in self.rows[-WINDOW:]]) / 10.0
                bar.set_postfix(episodes=len(self.rows), window_mean_s=f"{d.mean():.2f}",
                                cyc_s=f"{self.cycles / max(time.time() - t0, 1e-9):,.0f}")
            if self.done():
                return False
            if self.sim_hours >= self.next_eval:
                self.evaluate()
                self.next_eval += float(self.cfg["eval_every_sim_hours"])
            if self.sim_hours >= self.next_checkpoint:
                self.wall_before = time.time() - t0
                self.checkpoint()
                self.next_checkpoint += float(self.cfg["checkpoint_every_sim_hours"])
            return True

        if not self.done():
            if self.cfg.get("fused", True) and getattr(self.entry.agent_cls, "fused", False):
                self._run_fused(on_episode)
            else:
                self.game.run([self.agents], POLICY_EXTERNAL, on_episode)
        self.wall_before = time.time() - t0

    def _run_fused(self, on_episode: Any) -> None:
        from ..algorithms.sarsa.fused import share_storage, train_fused

        stacked = share_storage(self.agents)
        budget = self.cfg["budget"]
        while True:
            stop = min(self.next_checkpoint, self.next_eval,
                       budget["sim_hours"] if budget.get("sim_hours") is not None else np.inf)
            left = budget["episodes"] - len(self.rows) if budget.get("episodes") is not None else 4096
            for ep in train_fused(self.game, self.agents, stacked, self.cycles, stop, min(left, 4096)):
                if not on_episode(ep):
                    return

    def evaluate(self) -> None:
        """A frozen evaluation (§12.2 evaluation mode: greedy, no updates) of the current learners on
        fixed evaluation fields (the same episodes' random streams at every evaluation, apart from the
        training field's). The learners' exploration streams are restored afterwards, so training goes
        on exactly as without the evaluation."""
        rngs = [a.rng.copy() for a in self.agents]
        for a in self.agents:
            a.set_learning(False)
        number = 1 + (self.eval_rows[-1][1] if self.eval_rows else 0)
        game = Game(self.task, int(self.cfg["seed"]), first_field=EVAL_FIELD)
        n_eps = int(self.cfg.get("eval_episodes", 100))
        eps: list[Episode] = []
        game.run([self.agents], POLICY_EXTERNAL, lambda ep: (eps.append(ep), len(eps) < n_eps)[1])
        for a, r in zip(self.agents, rngs):
            a.set_learning(True)
            a.rng[...] = r
        self.eval_rows += [(self.sim_hours, number, ep.number, ep.duration, ep.reason) for ep in eps]

    # -- checkpoints --------------------------------------------------------------------------
    def checkpoint(self) -> None:
        """Write checkpoint/ atomically: a new folder renamed over the old one."""
        final = self.out / "checkpoint"
        tmp = self.out / "checkpoint.tmp"
        if tmp.exists():
            shutil.rmtree(tmp)
        tmp.mkdir()
        for k, agent in enumerate(self.agents):
            agent.save(tmp / f"keeper_{k + 1}.npz")
        w = self.game.world
        df = episodes_frame(self.rows)
        ev = evaluations_frame(self.eval_rows)
        np.savez(tmp / "game.npz", **{f"world_{k}": getattr(w, k) for k in _WORLD_ARRAYS},
                 **{f"game_{k}": getattr(self.game, k) for k in _GAME_ARRAYS},
                 **{f"rows_{c}": df[c].to_numpy() for c in df.columns if c != "reason"},
                 rows_reason=df["reason"].to_numpy().astype("U1"),
                 **{f"eval_{c}": ev[c].to_numpy() for c in ev.columns if c != "reason"},
                 eval_reason=ev["reason"].to_numpy().astype("U1"))
        write_json_atomic(tmp / "state.json", {"task": self.task.name, "episodes": len(self.rows),
                                               "cycles": self.cycles, "wall_s": self.wall_before,
                                               "next_checkpoint": self.next_checkpoint,
                                               "next_eval": self.next_eval if np.isfinite(self.next_eval) else None,
                                               "config": self.cfg})
        old = self.out / "checkpoint.old"
        if final.exists():
            os.replace(final, old)
        os.replace(tmp, final)
        if old.exists():
            shutil.rmtree(old)

    def restore(self) -> None:
        """Load checkpoint/ of self.out (written by checkpoint() for the same config)."""
        ck = self.out / "checkpoint"
        try:
            state = json.loads((ck / "state.json").read_text())
            if state["config"] != self.cfg or state["task"] != self.task.name:
                raise ConfigError(f"resume: {ck} was written for another configuration")
            for k, agent in enumerate(self.agents):
                agent.load(ck / f"keeper_{k + 1}.npz")
            with np.load(ck / "game.npz", allow_pickle=False) as f:
                w = self.game.world
                for k in _WORLD_ARRAYS:
                    _copy_into(getattr(w, k), f[f"world_{k}"], f"world {k}")
                for k in _GAME_ARRAYS:
                    _copy_into(getattr(self.game, k), f[f"game_{k}"], f"game {k}")
                cols = [f[f"rows_{c}"] for c in ("episode", "start", "end", "duration", "reason", "sim_hours", "wall_s")]
                self.rows = [(int(a), int(b), int(c), int(d), str(e), float(h), float(t)) for a, b, c, d, e, h, t in zip(*cols)]
                ecols = [f[f"eval_{c}"] for c in EVAL_COLUMNS]
                self.eval_rows = [(float(h), int(i), int(n), int(d), str(r)) for h, i, n, d, r in zip(*ecols)]
        except ConfigError:
            raise
        except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as e:  # JSONDecodeError is a ValueError
            raise ConfigError(f"resume: the checkpoint in {ck} is missing or corrupt ({type(e).__name__}: {e})") from None
        if len(self.rows) != state["episodes"]:
            raise ConfigError(f"resume: the checkpoint in {ck} is corrupt (episode count)")
        self.cycles = int(state["cycles"])
        self.wall_before = float(state["wall_s"])
        self.next_checkpoint = float(state["next_checkpoint"])
        self.next_eval = float(state["next_eval"]) if state.get("next_eval") is not None else np.inf


def _copy_into(dst: np.ndarray, src: np.ndarray, what: str) -> None:
    if src.shape != dst.shape or src.dtype != dst.dtype:
        raise ValueError(f"{what}: shape {src.shape} {src.dtype}, expected {dst.shape} {dst.dtype}")
    dst[...] = src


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
        ax.plot(g["h"], g["d"] / 10.0, "o-", label=f"frozen evaluation ({evals.groupby('evaluation').size().iloc[0]} episodes)")
        ax.legend(fontsize=8)
    ax.set_xlabel("simulated hours")
    ax.set_ylabel(f"mean episode duration (s), window {min(WINDOW, len(df))}")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    tmp = path.with_name(path.name + ".tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    os.replace(tmp, path)


def default_out(task: TaskSpec, name: str) -> Path:
    return Path("outputs") / "train" / task.task_id / name / time.strftime("%Y-%m-%d_%H-%M-%S")


def run_train(cfg: dict[str, Any]) -> tuple[Path, Summary]:
    """Train (or, with cfg['resume'], continue) and write the run folder."""
    resume = cfg.get("resume")
    if resume:
        out = Path(resume)
        try:
            meta = json.loads((out / "run.json").read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise ConfigError(f"resume: {str(out)!r} is not a train run folder ({type(e).__name__})") from None
        if meta.get("command") != "train":
            raise ConfigError(f"resume: {str(out)!r} is not a train run folder")
        cfg = meta["config"]
        trainer = Trainer(cfg, out)
        trainer.restore()
        run = RunFolder.reopen(out)
        try:
            kwy = KwyWriter(out / "episodes.kwy", trainer.task, keep_episodes=len(trainer.rows))
        except (OSError, ValueError) as e:
            raise ConfigError(f"resume: {e}") from None
    else:
        task, entry, _ = validate(cfg)
        out = Path(cfg["out"]) if cfg.get("out") else default_out(task, entry.name)
        cfg = {**cfg, "out": str(out)}
        trainer = Trainer(cfg, out)
        run = RunFolder(out, {"command": "train", "config": cfg, "task": trainer.task.name,
                              "task_id": trainer.task.task_id, "algorithm": trainer.entry.name, "seed": cfg["seed"]})
        kwy = KwyWriter(out / "episodes.kwy", trainer.task)
    budget = cfg["budget"]
    total = budget.get("sim_hours")
    bar = tqdm(total=total, initial=trainer.sim_hours if total else 0, unit="sim h",
               desc=f"train {trainer.entry.name} {trainer.task.name}", disable=not cfg.get("progress", True),
               file=sys.stderr, dynamic_ncols=True, bar_format="{l_bar}{bar}| {n:.2f}/{total_fmt} sim h [{elapsed}{postfix}]")
    try:
        trainer.run(kwy, bar)
    except BaseException as e:
        run.finish("failed", error=f"{type(e).__name__}: {e}")
        raise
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
    last_eval = evals[evals["evaluation"] == evals["evaluation"].max()] if len(evals) else None
    run.finish("complete", summary_last_window=dataclasses.asdict(s), episodes=len(df), cycles=trainer.cycles,
               last_evaluation=None if last_eval is None else {
                   "sim_hours": float(last_eval["sim_hours"].iloc[0]), "episodes": len(last_eval),
                   "mean_s": float(last_eval["duration"].mean() / 10.0)},
               sim_hours=trainer.sim_hours, cycles_per_s=round(trainer.cycles / max(trainer.wall_before, 1e-9), 1))
    return out, s
