"""The example plugin (examples/plugin): an external package registers `linear_q` through the entry-point
group keepaway_bench.algorithms, with its own Hydra YAML; train and eval run it from the CLI.

The plugin is installed into a temporary folder (not the venv) and put on PYTHONPATH of CLI subprocesses,
so the registry of the pytest process never loads it (the last test imports the agent class only).
"""

import json
import os
import shutil
import subprocess
import sys
from importlib.metadata import entry_points
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
TRAIN = ["algorithm=linear_q", "budget.sim_hours=0.02", "task.perception=full", "progress=false"]


@pytest.fixture(scope="module")
def plugin(tmp_path_factory):
    """The site folder the plugin is installed into (built from a copy, so no build/ or egg-info lands in
    examples/plugin)."""
    tmp = tmp_path_factory.mktemp("plugin")
    src = tmp / "src"
    shutil.copytree(ROOT / "examples" / "plugin", src,
                    ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__"))
    site = tmp / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
                    "--no-index", "--target", str(site), str(src)], check=True, cwd=ROOT)
    return site


def cli(*args, site=None):
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(site), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([sys.executable, "-m", "keepaway_bench.cli", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def trained(plugin, tmp_path_factory):
    out = tmp_path_factory.mktemp("train") / "run"
    # with frozen evaluations on the way (the runner saves and reloads the learners around each)
    p = cli("train", *TRAIN, f"out={out}", "eval_every_sim_hours=0.01", "eval_episodes=2", site=plugin)
    assert p.returncode == 0, p.stderr
    return out


def test_the_plugin_ships_its_yaml_and_entry_point(plugin):
    assert (plugin / "keepaway_plugin_example" / "configs" / "algorithm" / "linear_q.yaml").is_file()
    (dist,) = plugin.glob("keepaway_plugin_example-*.dist-info")
    assert "keepaway_bench.algorithms" in (dist / "entry_points.txt").read_text()


def test_train_runs_the_plugin_algorithm(trained):
    meta = json.loads((trained / "run.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == "linear_q"
    assert pd.read_parquet(trained / "episodes.parquet")["duration"].sum() >= 720  # 0.02 simulated hours
    ev = pd.read_parquet(trained / "evaluations.parquet")
    assert len(ev) >= 2 and (ev.groupby("evaluation").size() == 2).all()
    for k in (1, 2, 3):
        with np.load(trained / "checkpoint" / f"keeper_{k}.npz", allow_pickle=False) as f:
            assert f["w"].shape == (3, 14) and np.count_nonzero(f["w"]) > 0  # it learned something


def test_eval_runs_the_saved_plugin_agents(plugin, trained, tmp_path):
    out = tmp_path / "eval"
    p = cli("eval", f"run={trained}", "episodes=20", f"out={out}", "progress=false", site=plugin)
    assert p.returncode == 0, p.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "complete"
    assert len(pd.read_parquet(out / "episodes.parquet")) == 20


def test_a_bad_plugin_config_value_is_a_one_line_error(plugin, tmp_path):
    p = cli("train", *TRAIN, "algorithm.alpha=-1", f"out={tmp_path / 'run'}", site=plugin)
    assert p.returncode == 2
    assert len(p.stderr.strip().splitlines()) == 1 and "algorithm.alpha" in p.stderr
    assert not (tmp_path / "run").exists()


def test_without_the_plugin_linear_q_is_unknown(tmp_path):
    if any(ep.name == "linear_q" for ep in entry_points(group="keepaway_bench.algorithms")):
        pytest.skip("the example plugin is installed in this environment")
    p = cli("train", *TRAIN, f"out={tmp_path / 'run'}")
    assert p.returncode == 2
    assert "linear_q" in p.stderr and "sarsa" in p.stderr and "handcoded" in p.stderr  # lists the registered ones


def test_the_agent_learns_saves_and_refuses_another_task(plugin, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin))
    from keepaway_plugin_example.linear_q import LinearQAgent, LinearQConfig

    from keepaway_bench.task import ConfigError

    with pytest.raises(ConfigError, match="algorithm.epsilon"):
        LinearQAgent(3, 2, LinearQConfig(epsilon=2.0))
    agent = LinearQAgent(3, 2, LinearQConfig(epsilon=0.0), seed=1)
    obs = np.linspace(1.0, 15.0, 13).astype(np.float32)
    for _ in range(300):  # the same decision always lasts 20 cycles and ends the episode: Q(s, a) -> 20
        a = agent.start_episode(obs)
        agent.end_episode(20.0)
    assert agent.w[a] @ agent._features(obs) == pytest.approx(20.0, rel=0.05)
    agent.save(tmp_path / "k.npz")
    draws = agent.rng.random(3)
    copy = LinearQAgent(3, 2, LinearQConfig(epsilon=0.0), seed=99)
    copy.load(tmp_path / "k.npz")
    assert np.array_equal(copy.w, agent.w) and np.array_equal(copy.rng.random(3), draws)
    copy.set_learning(False)
    w = copy.w.copy()
    copy.start_episode(obs), copy.step(5.0, obs), copy.end_episode(3.0)
    assert np.array_equal(copy.w, w)  # frozen: no updates
    copy.load(tmp_path / "k.npz")
    assert copy.learning  # the learning switch is part of the saved state (the runner's frozen evaluations)
    with pytest.raises(ValueError, match="another linear_q task"):
        LinearQAgent(4, 3).load(tmp_path / "k.npz")
