"""linear_q: SMDP Q-learning with one linear function of the state vector per action.

Features x(s): the 4n+2m-3 state variables scaled to about [0, 1] (distances / distance_scale, the last
n-1 entries, angles in degrees, / 180) and a bias 1. Q(s, a) = w[a] . x(s). The reward of a decision is
the number of cycles until the keeper's next decision (or the episode end), gamma is 1, so Q(s, a)
estimates the cycles the keepers still keep the ball. At each decision of a keeper:

    delta = r + max_b Q(s', b) - Q(s, a)      (at the episode end: delta = r - Q(s, a))
    w[a] += alpha / len(x) * delta * x(s)

and the next action is epsilon-greedy in Q(s', .) (greedy without updates when learning is off).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from keepaway_bench.algorithms.base import AlgorithmConfig
from keepaway_bench.task import ConfigError


@dataclass
class LinearQConfig(AlgorithmConfig):
    """Fields of configs/algorithm/linear_q.yaml (each documented there)."""

    alpha: float = 0.1
    epsilon: float = 0.05
    distance_scale: float = 20.0


def _check(c: LinearQConfig) -> None:
    """One-line errors naming the field and the allowed values."""
    def number(v: object) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool)

    rules = [("alpha", number(c.alpha) and 0 < c.alpha <= 1, "a number in (0, 1]"),
             ("epsilon", number(c.epsilon) and 0 <= c.epsilon <= 1, "a number in [0, 1]"),
             ("distance_scale", number(c.distance_scale) and c.distance_scale > 0, "a number > 0 (metres)")]
    for name, ok, allowed in rules:
        if not ok:
            raise ConfigError(f"algorithm.{name}: {getattr(c, name)!r} is out of range; allowed: {allowed}")


class LinearQAgent:
    """One keeper's linear SMDP Q-learner (module docstring)."""

    def __init__(self, n_keepers: int, n_takers: int, config: LinearQConfig | None = None, seed: int = 0) -> None:
        self.config = config or LinearQConfig()
        _check(self.config)
        self.n, self.m = n_keepers, n_takers
        n_features = 4 * n_keepers + 2 * n_takers - 3 + 1
        self.scale = np.full(n_features - 1, float(self.config.distance_scale))
        self.scale[-(n_keepers - 1):] = 180.0  # the angles
        self.w = np.zeros((n_keepers, n_features))  # one weight vector per action
        self.step_size = self.config.alpha / n_features
        self.rng = np.random.default_rng(seed)
        self.learning = True
        self.x: np.ndarray | None = None  # features of this keeper's last decision, and its action
        self.a = 0

    def _features(self, obs: np.ndarray) -> np.ndarray:
        return np.append(np.asarray(obs, dtype=np.float64) / self.scale, 1.0)

    def _act(self, x: np.ndarray) -> int:
        q = self.w @ x
        if self.learning and self.rng.random() < self.config.epsilon:
            a = int(self.rng.integers(self.n))
        elif self.learning:  # ties (e.g. all weights 0) broken at random
            a = int(self.rng.choice(np.flatnonzero(q == q.max())))
        else:
            a = int(np.argmax(q))
        self.x, self.a = x, a
        return a

    def _update(self, target: float) -> None:
        if self.learning and self.x is not None:
            self.w[self.a] += self.step_size * (target - self.w[self.a] @ self.x) * self.x

    # -- the agent protocol (keepaway_bench.algorithms.base.Agent) ----------------------------
    def start_episode(self, obs: np.ndarray) -> int:
        return self._act(self._features(obs))

    def step(self, reward: float, obs: np.ndarray) -> int:
        x = self._features(obs)
        self._update(float(reward) + float((self.w @ x).max()))
        return self._act(x)

    def end_episode(self, reward: float) -> None:
        self._update(float(reward))
        self.x = None

    def set_learning(self, on: bool) -> None:
        """Off: greedy actions, no updates (frozen evaluation)."""
        self.learning = bool(on)

    # -- weights and random stream as an npz file, without pickle ----------------------------
    def _meta(self) -> str:
        return json.dumps({"algorithm": "linear_q", "keepers": self.n, "takers": self.m, "config": asdict(self.config)},
                          sort_keys=True)

    def save(self, path: str | Path) -> None:
        """Weights, exploration stream (its state as JSON text) and the learning switch."""
        np.savez(path, meta=np.array(self._meta()), w=self.w, rng=np.array(json.dumps(self.rng.bit_generator.state)),
                 learning=np.array(self.learning))

    def load(self, path: str | Path) -> None:
        """Load a file written by save() for the same task and config; anything else is a ValueError."""
        try:
            with np.load(path, allow_pickle=False) as f:
                meta, w, rng, learning = str(f["meta"]), f["w"], json.loads(str(f["rng"])), bool(f["learning"])
        except KeyError as e:
            raise ValueError(f"{path}: not a linear_q weight file (missing {e})") from None
        if meta != self._meta():
            raise ValueError(f"{path}: saved for another linear_q task or config ({meta}); expected {self._meta()}")
        self.w[...] = w
        self.rng.bit_generator.state = rng
        self.learning, self.x = learning, None
