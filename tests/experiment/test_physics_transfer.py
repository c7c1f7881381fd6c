"""Training and frozen evaluation across the physics backends (task.physics, docs/physics.md): every learner
path trains under pymunk, and ``eval run=<folder> physics=<backend>`` evaluates a trained run under the
other backend, labelled as such on the leaderboard."""

import json

import pytest

pytest.importorskip("pymunk")

from keepaway_bench.analysis.leaderboard import collect, leaderboard
from keepaway_bench.cli import main


@pytest.fixture(scope="module")
def sarsa_rcss(tmp_path_factory, train_tiny):
    return train_tiny(tmp_path_factory.mktemp("transfer") / "sarsa", "sarsa", hours=0.02)


@pytest.mark.parametrize("name", ["sarsa", "ppo", "ippo"])
def test_every_learner_path_trains_under_pymunk(tmp_path, train_tiny, name):
    """Sarsa (the generic path: the fused loop is rcss only), an SB3 learner on the gymnasium env and a
    multi-agent learner on the PettingZoo env."""
    out = train_tiny(tmp_path / name, name, "task.physics=pymunk", hours=0.01)
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete"
    assert meta["task"] == "3v2-20x20/modern/full/v1/pymunk"
    assert meta["episodes"] > 0


def test_a_trained_run_is_evaluated_under_the_other_backend(tmp_path, sarsa_rcss):
    rows = {}
    for physics in ("rcss", "pymunk"):
        out = tmp_path / physics
        assert main(["eval", f"run={sarsa_rcss}", f"physics={physics}", "episodes=20", "progress=false",
                     f"out={out}"]) == 0
        meta = json.loads((out / "run.json").read_text())
        assert meta["trained"]["physics"] == "rcss"
        assert meta["config"]["task"]["physics"] == physics
        rows[physics] = meta
    assert rows["pymunk"]["task"].endswith("/pymunk") and not rows["rcss"]["task"].endswith("/pymunk")
    runs, _, _ = collect([tmp_path])
    table = leaderboard(runs, bootstrap=200)
    labels = dict(zip(table["task"], table["algorithm"]))
    assert labels == {"3v2-20x20/modern/full/v1": "sarsa (frozen eval)",
                      "3v2-20x20/modern/full/v1/pymunk": "sarsa (trained under rcss) (frozen eval)"}


@pytest.mark.parametrize("args, message", [
    (["algorithm=handcoded", "physics=pymunk"], "physics: 'pymunk' acts only with run=<train run folder>"),
    (["physics=box2d"], "physics: 'box2d' is unknown; allowed: rcss, pymunk"),
])
def test_bad_physics_option_of_eval(tmp_path, sarsa_rcss, capsys, args, message):
    if "algorithm=handcoded" not in args:
        args = [f"run={sarsa_rcss}", *args]
    assert main(["eval", *args, "episodes=2", "progress=false", f"out={tmp_path / 'x'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "x").exists()


def test_fused_true_under_pymunk_is_refused_and_null_takes_the_python_path(tmp_path, capsys, train_tiny):
    """The fused Sarsa loop runs only the server's step: fused=true under pymunk is an option the backend
    cannot honour (one line, exit 2, no folder); the default (null) trains through the Python path."""
    assert main(["train", "algorithm=sarsa", "task.physics=pymunk", "fused=true", "budget.sim_hours=0.01",
                 "progress=false", f"out={tmp_path / 'x'}"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fused: true runs only the server's step (task.physics=rcss)" in err[0]
    assert not (tmp_path / "x").exists()
    out = train_tiny(tmp_path / "null", "sarsa", "task.physics=pymunk")
    assert json.loads((out / "run.json").read_text())["config"]["fused"] is None
