"""Fixtures shared across the test folders (tests/ mirrors the package: sim/, envs/, experiment/,
algorithms/, analysis/, render/, validation/)."""

from __future__ import annotations

import stat
from pathlib import Path
from typing import Callable

import pytest

import numpy as np

from keepaway_bench.cli import main
from keepaway_bench.sim import skills

TINY_LEARNER_SETTINGS = {  # a few hundred decisions of a tiny budget, with learning updates inside it
    "dqn": ["algorithm.learning_starts=50", "algorithm.exploration_decisions=200", "algorithm.train_freq=2"],
    "ppo": ["algorithm.n_envs=2", "algorithm.n_steps=32", "algorithm.batch_size=32", "algorithm.n_epochs=2"],
    "torchrl_dqn": ["algorithm.learning_starts=32", "algorithm.frames_per_batch=16", "algorithm.optim_steps=2"],
    "torchrl_ppo": ["algorithm.n_envs=2", "algorithm.n_steps=16", "algorithm.batch_size=16"],
    **{name: ["algorithm.n_envs=2", "algorithm.n_steps=16", "algorithm.minibatch_size=16", "algorithm.minibatch_iters=3",
              "algorithm.net_arch=[32,32]"] for name in ("ippo", "mappo")},
}


@pytest.fixture(scope="session")
def tiny_learner_settings() -> dict[str, list[str]]:
    """Per framework learner, the overrides that make a budget of hundredths of an hour train a little."""
    return TINY_LEARNER_SETTINGS


@pytest.fixture(scope="session")
def train_tiny() -> Callable[..., Path]:
    """``train_tiny(out, name, *overrides, hours=0.01, seed=0)``: train learner ``name`` under full
    perception for ``hours`` through the CLI (with its tiny settings) into ``out``; returns ``out``."""
    def train(out: Path, name: str, *overrides: str, hours: float = 0.01, seed: int = 0) -> Path:
        assert main(["train", f"algorithm={name}", "task.perception=full", "progress=false",
                     f"budget.sim_hours={hours}", f"seed={seed}", *TINY_LEARNER_SETTINGS.get(name, []), *overrides,
                     f"out={out}"]) == 0
        return out
    return train


@pytest.fixture
def fake_rcss(tmp_path: Path) -> Callable[..., Path]:
    """``fake_rcss(server_body, player_body=None)``: a fake installation prefix under tmp_path whose
    bin/rcssserver (and bin/keepaway_player, if given) are shell scripts with these bodies."""
    def make(server_body: str, player_body: str | None = None) -> Path:
        b = tmp_path / "prefix" / "bin"
        b.mkdir(parents=True, exist_ok=True)
        for name, body in (("rcssserver", server_body), ("keepaway_player", player_body)):
            if body is not None:
                f = b / name
                f.write_text("#!/bin/sh\n" + body + "\n")
                f.chmod(f.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
        return tmp_path / "prefix"
    return make


@pytest.fixture(scope="session")
def open_grid() -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """``open_grid(prm, pl)``: the get-open grid of beliefs pl (skills.fill_open_grid), which the field loop
    fills before a keeper's command under `full` perception; for tests that call the skills directly."""
    def fill(prm: np.ndarray, pl: np.ndarray) -> np.ndarray:
        grid = np.zeros((pl.shape[0] + 3, skills.OPEN_GRID**2))
        skills.fill_open_grid(prm, pl, grid)
        return grid
    return fill
