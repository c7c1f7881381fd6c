"""Capture one episode of a run folder by re-simulating it (the simulator is deterministic, spec §2.3).

An **eval** run folder is replayed with what its run.json recorded: the task, seed, first field, and the
policy (a benchmark policy on the native or the Python path, or a train run's saved agents); episode K
is row K of its episodes.parquet, which names its field and its number on that field, and that field is
re-simulated alone (it plays the same episodes alone as in the evaluation's batch, docs/evaluation.md). A
**train** run folder is replayed as its saved agents, frozen, on its evaluation fields (``EVAL_FIELD``..,
``eval_fields`` of them): the episodes of ``keepaway-bench eval run=<train folder> seed=<the train run's
seed> episodes=<eval_episodes> fields=<its eval_fields>``.

Episodes before the wanted one run at full speed; the wanted one runs one cycle per engine call
(``engine.advance(..., until=t + 1)``, or :meth:`Game.advance` with ``until`` on the Python agent path),
which changes no episode: the engine's ``until`` stop is a pause between cycles. Frame i is the state at
the start of global cycle ``start + i``, before anyone acts (frame 0: the reset layout), so an episode of
``duration`` cycles has ``duration`` frames; the terminal state (at ``end``) is not observable, as the
referee resets the field in the step that ends the episode (§6.1).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..algorithms.base import AlgorithmEntry, field_team, torch_threads
from ..game import Episode, Game, as_action, ended_episode
from ..sim import engine
from ..sim.native_policy import POLICY_EXTERNAL
from ..sim.world import CYCLE, EP_NUMBER, EP_START, EV_END, EVENT, PASS_TARGET
from ..task import ConfigError, TaskSpec

REASONS = {"o": "ball out of the region", "t": "ball taken", "x": "truncated"}


@dataclass(frozen=True)
class Decision:
    """A keeper's decision (§13): at global ``cycle``, keeper ``keeper`` (0-based) chose ``action`` (0 hold,
    a > 0 pass to K(a+1), its a-th closest teammate); ``receiver``: that teammate (0-based), -1 for a hold
    or when the engine reset the field before the pass was kicked."""

    cycle: int
    keeper: int
    action: int
    receiver: int = -1

    def text(self) -> str:
        if self.action == 0:
            return "hold"
        to = f"#{self.receiver + 1} " if self.receiver >= 0 else ""
        return f"pass to {to}(K{self.action + 1})"


@dataclass
class Replay:
    """One episode, cycle by cycle. ``players`` (T, P, 6): columns PX, PY, PVX, PVY, PBODY, PNECK of
    keepers 1..n then takers 1..m; ``ball`` (T, 4): x, y, vx, vy; ``cycles`` (T,) global cycles,
    start..end-1 (module docstring); ``record``: the run's episodes.parquet row, if it has one."""

    task: TaskSpec
    episode: Episode
    cycles: np.ndarray
    players: np.ndarray
    ball: np.ndarray
    decisions: list[Decision]
    source: dict[str, Any] = field(default_factory=dict)  # run folder, command, algorithm, seed, path
    record: dict[str, Any] | None = None

    @property
    def frames(self) -> int:
        return len(self.cycles)

    def decisions_at(self) -> dict[int, list[Decision]]:
        """Frame index -> the decisions of that cycle."""
        out: dict[int, list[Decision]] = {}
        for d in self.decisions:
            out.setdefault(d.cycle - self.episode.start, []).append(d)
        return out

    def title(self) -> str:
        s = self.source
        return f"{s.get('algorithm', '?')} on {self.task.name}, episode {self.episode.number}"


def read_run(run_dir: Path) -> dict[str, Any]:
    """run.json of an eval or train run folder; anything else is a one-line ConfigError."""
    try:
        meta = json.loads((Path(run_dir) / "run.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ConfigError(f"run: {str(run_dir)!r} is not a run folder ({type(e).__name__} reading run.json); "
                          "allowed: an eval or train run folder") from None
    if not isinstance(meta, dict) or meta.get("command") not in ("eval", "train") or "config" not in meta:
        cmd = meta.get("command") if isinstance(meta, dict) else None
        raise ConfigError(f"run: {str(run_dir)!r} is not a run folder (command {cmd!r}); "
                          "allowed: an eval or train run folder")
    from ..experiment.run_folder import recorded_task

    return recorded_task(meta)


def _episode_row(run_dir: Path, meta: dict[str, Any], episode: int) -> tuple[dict[str, Any] | None, int, int]:
    """Check ``episode`` against the run's episodes: (the eval run's episodes.parquet row, the episode's
    field counted from the run's first field, its number on that field)."""
    if isinstance(episode, bool) or not isinstance(episode, (int, np.integer)):
        raise ConfigError(f"episode: {episode!r} is not allowed; allowed: integers >= 1")
    if meta["command"] == "train":
        from ..experiment.evaluate import eval_fields, field_quotas

        cfg = meta["config"]
        n = cfg.get("eval_episodes", 100)
        if not 1 <= episode <= n:
            raise ConfigError(f"episode: {episode} is out of range; allowed: 1..{n} (the train run's eval_episodes)")
        ends = np.cumsum(field_quotas(n, eval_fields(cfg)))
        f = int(np.searchsorted(ends, episode))  # the evaluation's fields play one after another
        return None, f, int(episode - (ends[f - 1] if f else 0))
    import pandas as pd

    try:
        df = pd.read_parquet(Path(run_dir) / "episodes.parquet")
    except (OSError, ValueError) as e:
        raise ConfigError(f"run: {str(run_dir)!r} has no readable episodes.parquet ({type(e).__name__}); "
                          "allowed: a complete eval run folder") from None
    if not 1 <= episode <= len(df):
        raise ConfigError(f"episode: {episode} is out of range; allowed: 1..{len(df)} (the run's episodes)")
    row = {k: (v.item() if hasattr(v, "item") else v) for k, v in df.iloc[episode - 1].items()}
    if "field" not in row:  # an evaluation made on one field, before evaluations had fields
        return row, 0, episode
    return row, int(row["field"]), int(row["field_episode"])


def _setup(run_dir: Path, meta: dict[str, Any], field: int) -> tuple[TaskSpec, AlgorithmEntry, list, int, Game, dict]:
    """Task, algorithm, agents, policy code and a fresh one-field Game of field ``field`` (counted from
    the run's first field) as the run had them."""
    from ..experiment.agents import load_agents, native_setup, resolve_algorithm
    from ..experiment.evaluate import EVAL_FIELD

    cfg = meta["config"]
    seed = int(meta.get("seed", cfg.get("seed", 0)))
    if meta["command"] == "train" or meta.get("trained"):
        src = run_dir if meta["command"] == "train" else Path(meta["trained"]["run"])
        try:
            task, entry, agents, _ = load_agents(src)
        except ConfigError as e:
            raise ConfigError(f"run: the saved agents of {str(src)!r} cannot be loaded ({e})") from None
        first = (EVAL_FIELD if meta["command"] == "train" else int(meta.get("first_field", EVAL_FIELD))) + field
        game = Game(task, seed, batch=1, first_field=first)
        return task, entry, field_team(agents, first), POLICY_EXTERNAL, game, {
            "seed": seed, "first_field": first, "path": "python", "trained": str(src)}
    task = TaskSpec.from_mapping(cfg["task"])
    entry, agent_cfg = resolve_algorithm(cfg, learner=False, task=task)
    agents = entry.make_team(task, agent_cfg, seed)
    has_native = entry.native_policy != POLICY_EXTERNAL
    path = meta.get("path", "native" if cfg.get("native", True) and has_native else "python")
    if path == "native" and not has_native:
        raise ConfigError(f"run: {str(run_dir)!r} records the native path, which {entry.name!r} does not have")
    policy, prm = native_setup(entry, agents, task, path == "native")
    first = int(meta.get("first_field", 0)) + field
    game = Game(task, seed, batch=1, first_field=first, prm=prm)
    return task, entry, field_team(agents, first), policy, game, {"seed": seed, "first_field": first, "path": path}


def _decide(game: Game, agents: list, t: int, decisions: list[Decision]) -> None:
    """The pending keepers' actions, exactly as Game.run's Python agent loop takes them."""
    n = game.n
    while game.pending.any():
        d = game.begin(np.flatnonzero(game.pending.any(axis=1)))
        acts = np.empty(len(d.fields), dtype=np.int64)
        for i, k in enumerate(d.keeper):
            agent = agents[int(k)]
            a = agent.start_episode(d.obs[i]) if d.first[i] else agent.step(float(d.keeper_reward[i]), d.obs[i])
            acts[i] = as_action(a, n, int(k))
            decisions.append(Decision(t, int(k), int(acts[i])))
        game.act(d.fields, d.keeper, acts)


def _play(game: Game, agents: list, policy: int, episode: int):
    """Run to episode ``episode`` of field 0 and capture it cycle by cycle."""
    w = game.world
    fi = w.fi[0]
    if episode > 1:  # the episodes before, at full speed, as the run played them
        game.run([agents] if policy == POLICY_EXTERNAL else None, policy, lambda ep: ep.number < episode - 1)
    if int(fi[EP_NUMBER]) != episode or int(fi[CYCLE]) != int(fi[EP_START]):
        raise RuntimeError(f"replay: expected the start of episode {episode}, got episode {int(fi[EP_NUMBER])} "
                           f"at cycle {int(fi[CYCLE])}")
    cycles: list[int] = []
    players: list[np.ndarray] = []
    ball: list[np.ndarray] = []
    decisions: list[Decision] = []
    while True:
        t = int(fi[CYCLE])
        if not cycles or cycles[-1] != t:
            cycles.append(t)
            players.append(w.players[0].copy())
            ball.append(w.ball[0].copy())
        if policy == POLICY_EXTERNAL:
            game.advance(until=t + 1)
            if game.pending.any():  # decisions of cycle t; the next advance steps
                _decide(game, agents, t, decisions)
                continue
            ended = bool(game.ended[0])
            if ended:
                for k in np.flatnonzero(game.keeper_decided[0]):
                    agents[int(k)].end_episode(float(game.final_keeper[0, k]))
        else:
            w.actions[0, :] = -1  # read only for deciding keepers, which the native policy writes first
            engine.advance(w, policy, parallel=game.parallel, until=t + 1)
            for k in np.flatnonzero(w.actions[0] >= 0):
                decisions.append(Decision(t, int(k), int(w.actions[0, k])))
            ended = int(fi[EVENT]) == EV_END
        # the receivers the pass decisions of cycle t fixed in this step (§17, Q9); a reset clears them
        for i in range(len(decisions)):
            d = decisions[i]
            if d.cycle == t and d.action > 0 and d.receiver < 0 and not ended:
                decisions[i] = Decision(d.cycle, d.keeper, d.action, int(w.kbook[0, d.keeper, PASS_TARGET]))
        if ended:
            return ended_episode(w, 0), np.array(cycles, dtype=np.int64), np.array(players), np.array(ball), decisions


def capture(run_dir: str | Path, episode: int = 1) -> Replay:
    """Episode ``episode`` (1-based) of the run folder ``run_dir``, re-simulated (module docstring). For an eval
    run the captured episode must be row ``episode`` of its episodes.parquet, else ConfigError."""
    run_dir = Path(run_dir)
    meta = read_run(run_dir)
    record, field_index, field_episode = _episode_row(run_dir, meta, episode)
    task, entry, agents, policy, game, how = _setup(run_dir, meta, field_index)
    with torch_threads(entry):
        ep, cycles, players, ball, decisions = _play(game, agents, policy, field_episode)
    # a row of a one-field run has the field's own clock; rows of many fields a merged clock (durations agree)
    on_field = record is not None and "field" not in record
    got = (ep.start, ep.end, ep.reason) if on_field else (ep.duration, ep.reason)
    if record is not None and got != ((int(record["start"]), int(record["end"]), str(record["reason"])) if on_field
                                      else (int(record["duration"]), str(record["reason"]))):
        raise ConfigError(f"run: episode {episode} replays as cycles {ep.start}..{ep.end} ({ep.reason}) of field "
                          f"{how['first_field']}, but the run recorded {record['duration']} cycles ({record['reason']}); "
                          f"the simulator or the policy changed since the run (its git commit {meta.get('git_commit')})")
    source = {"run": str(run_dir), "command": meta["command"], "algorithm": meta.get("algorithm", entry.name), **how}
    # numbered as the run numbers it (episode K of its episodes), on its field's own clock
    return Replay(task, dataclasses.replace(ep, number=int(episode)), cycles, players, ball, decisions, source, record)
