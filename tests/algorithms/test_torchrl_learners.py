"""The TorchRL learners (algorithms/torchrl.py): train through the CLI, frozen agents from the checkpoint,
determinism, refused checkpoints and configs."""

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("torchrl")

import torch  # noqa: E402

from keepaway_bench.algorithms.torchrl import (  # noqa: E402
    TorchRLDQN,
    TorchRLDQNConfig,
    TorchRLPPO,
    TorchRLPPOConfig,
)
from keepaway_bench.cli import main  # noqa: E402
from keepaway_bench.experiment.train import evaluate_agents  # noqa: E402
from keepaway_bench.task import ConfigError, TaskSpec  # noqa: E402

HOURS = 0.02
CYCLES = round(HOURS * 36000)
# tiny batches so that the 0.02-hour budget (about 140 decisions) trains several times
SMALL = {
    "torchrl_dqn": ["algorithm.learning_starts=32", "algorithm.frames_per_batch=16", "algorithm.optim_steps=4",
                    "algorithm.target_update_interval=8", "algorithm.batch_size=16"],
    "torchrl_ppo": ["algorithm.n_envs=4", "algorithm.n_steps=8", "algorithm.batch_size=16", "algorithm.n_epochs=2"],
}
LEARNERS = {"torchrl_dqn": (TorchRLDQN, TorchRLDQNConfig), "torchrl_ppo": (TorchRLPPO, TorchRLPPOConfig)}
TASK = TaskSpec(perception="full")


def train(name, out, seed=1, extra=()):
    args = ["train", f"algorithm={name}", f"budget.sim_hours={HOURS}", "task.perception=full", f"out={out}",
            "progress=false", f"seed={seed}", *SMALL[name], *extra]
    assert main(args) == 0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each learner trained twice with the same seed."""
    base = tmp_path_factory.mktemp("torchrl")
    return {name: [train(name, base / f"{name}_{i}") for i in range(2)] for name in LEARNERS}


@pytest.mark.parametrize("name", list(LEARNERS))
def test_trains_through_the_cli_and_its_checkpoint_plays(runs, name):
    out = runs[name][0]
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == name
    df = pd.read_parquet(out / "episodes.parquet")
    assert df["duration"].sum() >= CYCLES and df["duration"].sum() == meta["cycles"]
    assert df["sim_hours"].iloc[-2] < HOURS <= df["sim_hours"].iloc[-1]  # no episode after the budget
    assert meta["decisions"] > 0
    ck = out / "checkpoint"
    assert sorted(p.name for p in ck.iterdir()) == ["policy.json", "policy.pt", "state.json"]
    cls, cfg = LEARNERS[name]
    agents = cls.load(ck, TASK, cfg()).agents()
    assert len(agents) == TASK.keepers
    eps = evaluate_agents(TASK, 0, agents, 3, 3)
    assert len(eps) == 3 and all(ep.duration > 0 and ep.reason in ("o", "t") for ep in eps)
    # the frozen agent is the trained network, greedy on the scaled state vector
    state = torch.load(ck / "policy.pt", weights_only=True)
    loaded = cls.load(ck, TASK, cfg())
    assert all(torch.equal(v, loaded.net.state_dict()[k]) for k, v in state.items())
    obs = np.linspace(1.0, 30.0, TASK.n_features).astype(np.float32)
    scale = np.full(TASK.n_features, 20.0, np.float32)  # metres / the region's side, degrees / 180
    scale[-(TASK.keepers - 1):] = 180.0
    for x in (obs, obs[::-1].copy(), obs * 0.1):
        with torch.no_grad():
            q = loaded.net(torch.from_numpy(x / scale))
        assert agents[0].start_episode(x) == int(q.argmax())


@pytest.mark.parametrize("name", list(LEARNERS))
def test_the_same_seed_gives_the_same_run(runs, name):
    a, b = (pd.read_parquet(r / "episodes.parquet") for r in runs[name])
    assert len(a) > 5
    pd.testing.assert_frame_equal(a[["duration", "reason"]], b[["duration", "reason"]])
    wa, wb = (torch.load(r / "checkpoint" / "policy.pt", weights_only=True) for r in runs[name])
    assert all(torch.equal(wa[k], wb[k]) for k in wa)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_the_env_is_seeded_before_torchrl_checks_its_specs(name, monkeypatch, tmp_path):
    """GymWrapper checks its specs by playing a few random steps, drawn from torch's generator. From an
    unseeded env start their number varied, and 2 of 20 torchrl_ppo runs with one seed trained from
    another generator state: the env's first reset must carry the run's seed."""
    from keepaway_bench.envs import KeepawayEnv, KeepawayVectorEnv

    seeds = []
    for cls in (KeepawayEnv, KeepawayVectorEnv):
        def spy(self, *args, _reset=cls.reset, **kwargs):
            seeds.append(kwargs.get("seed"))
            return _reset(self, *args, **kwargs)
        monkeypatch.setattr(cls, "reset", spy)
    train(name, tmp_path / "run", seed=5)
    assert seeds[0] == 5


@pytest.mark.parametrize("ended", [[True, True], [True, False], [False, True]])
def test_the_scaled_vector_env_keeps_one_final_observation_per_field(ended):
    """TorchRL reads info["final_obs"] as one object per field. When every field ended in one step, the
    observations must not be stacked into a 2-D array (torchrl_ppo with n_envs=2 crashed on it)."""
    from keepaway_bench.algorithms.common import feature_scale
    from keepaway_bench.algorithms.torchrl import _scaled_vector_env
    from keepaway_bench.envs import KeepawayVectorEnv

    venv = KeepawayVectorEnv(2, TASK, parallel=False)
    venv.reset(seed=0)
    last = np.full((2, TASK.n_features), 2.0, dtype=np.float32)
    mask = np.array(ended)
    info = {"final_obs": [last[b] if ended[b] else None for b in range(2)], "_final_obs": mask}
    venv.step = lambda actions: (last, np.zeros(2), mask, np.zeros(2, dtype=bool), info)
    scale = feature_scale(TASK)
    *_, kept = _scaled_vector_env(venv, scale).step(np.zeros(2, dtype=np.int64))
    assert kept["final_obs"].shape == (2,)
    for b in range(2):
        if ended[b]:
            np.testing.assert_array_equal(kept["final_obs"][b], (last[b] / scale).astype(np.float32))
        else:
            assert kept["final_obs"][b] is None


def test_another_seed_gives_another_run(runs, tmp_path):
    other = train("torchrl_ppo", tmp_path / "other", seed=2)
    a, b = (pd.read_parquet(r / "episodes.parquet") for r in (runs["torchrl_ppo"][0], other))
    assert not a["duration"].equals(b["duration"])


@pytest.mark.parametrize("name", list(LEARNERS))
def test_a_checkpoint_of_another_task_or_a_corrupt_one_is_refused(runs, name, tmp_path):
    cls, cfg = LEARNERS[name]
    ck = runs[name][0] / "checkpoint"
    with pytest.raises(ConfigError, match="trained for another task") as e:
        cls.load(ck, TaskSpec(keepers=4, takers=3, length=30, width=30, perception="full"), cfg())
    assert "\n" not in str(e.value)
    other = LEARNERS["torchrl_ppo" if name == "torchrl_dqn" else "torchrl_dqn"][0]
    with pytest.raises(ConfigError, match="agent, not"):
        other.load(ck, TASK, cfg())
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "policy.json").write_bytes((ck / "policy.json").read_bytes())
    (bad / "policy.pt").write_bytes((ck / "policy.pt").read_bytes()[:200])
    with pytest.raises(ConfigError, match="policy.pt is missing or not") as e:
        cls.load(bad, TASK, cfg())
    assert "\n" not in str(e.value)
    (bad / "policy.pt").unlink()
    with pytest.raises(ConfigError, match="policy.pt is missing or not"):
        cls.load(bad, TASK, cfg())
    (bad / "policy.json").write_text("{not json")
    with pytest.raises(ConfigError, match="policy.json is missing or corrupt"):
        cls.load(bad, TASK, cfg())


@pytest.mark.parametrize("args, message", [
    (["algorithm=torchrl_dqn", "algorithm.learning_rate=-1"],
     "algorithm.learning_rate: -1 is out of range; allowed: finite numbers > 0"),
    (["algorithm=torchrl_dqn", "algorithm.exploration_final_eps=2"],
     "algorithm.exploration_final_eps: 2 is out of range; allowed: a number in [0, 1]"),
    (["algorithm=torchrl_ppo", "algorithm.n_envs=0"], "algorithm.n_envs: 0 is out of range; allowed: integers > 0"),
    (["algorithm=torchrl_ppo", "algorithm.batch_size=9999"], "algorithm.batch_size: 9999 is out of range"),
    (["algorithm=torchrl_ppo", "algorithm.net_arch=[]"], "algorithm.net_arch: [] is not allowed"),
])
def test_a_bad_config_value_is_one_line_and_writes_nothing(tmp_path, capsys, args, message):
    out = tmp_path / "run"
    assert main(["train", "progress=false", f"out={out}", "budget.sim_hours=0.01", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize("name", list(LEARNERS))
def test_yaml_lists_exactly_the_config_fields(name):
    from dataclasses import asdict
    from pathlib import Path

    import yaml

    path = Path(__file__).parents[2] / "configs" / "algorithm" / f"{name}.yaml"
    data = yaml.safe_load(path.read_text())
    assert data.pop("name") == name
    defaults = asdict(LEARNERS[name][1]())
    assert data == defaults


class _Session:
    """What learn() sees of a train run: records episodes, stops after ``decisions``."""

    def __init__(self, decisions):
        self.left, self.steps, self.episodes, self.first = decisions, [], [], None

    def record(self, ep):
        self.episodes.append(ep)

    def step(self, learner, n):
        if self.first is None:  # the weights before any update
            self.first = {k: v.clone() for k, v in learner.net.state_dict().items()}
        self.steps.append(n)
        self.left -= n
        return self.left > 0

    resume_state = None  # a new run
    logging = False  # train logger=none: no scalars (Session.logging)

    def safe_point(self, learner, train_state) -> None:
        return None  # no checkpoints


@pytest.mark.parametrize("name, config, batch", [
    ("torchrl_dqn", TorchRLDQNConfig(learning_starts=16, frames_per_batch=16, optim_steps=2, batch_size=8), 16),
    ("torchrl_ppo", TorchRLPPOConfig(n_envs=3, n_steps=8, batch_size=8, n_epochs=1), 24),
])
def test_the_network_sees_the_scaled_state_in_training(monkeypatch, name, config, batch):
    """Every observation a network gets in training is the state vector divided by feature_scale (as the
    frozen agents do), the session is stepped once per collected batch with its decisions, and the
    updates reach the network that is saved and played."""
    from keepaway_bench.algorithms import torchrl as mod

    seen = []
    make = mod._mlp

    def record(module, inputs):
        x = inputs[0]
        if not torch._C._functorch.is_batchedtensor(x):  # GAE runs the critic under vmap
            seen.append(x.detach().clone().reshape(-1, TASK.n_features))

    def recording_mlp(*args):
        net = make(*args)
        net.register_forward_pre_hook(record)
        return net

    monkeypatch.setattr(mod, "_mlp", recording_mlp)
    session = _Session(200)
    cls = LEARNERS[name][0]
    learner = cls.learn(TASK, config, 0, session)
    assert session.steps and set(session.steps) == {batch} and session.episodes
    assert any(not torch.equal(v, learner.net.state_dict()[k]) for k, v in session.first.items())
    x = torch.cat(seen)
    assert len(x) >= 200 and x.min() >= 0
    assert x[:, :-(TASK.keepers - 1)].max() <= np.sqrt(2) * 1.01  # distances / 20 m
    assert x[:, -(TASK.keepers - 1):].max() <= 1.0  # angles / 180 degrees
    assert x.max() > 0.3  # not all zeros (a missing observation)


@pytest.mark.parametrize("name", list(LEARNERS))
def test_eval_run_plays_the_saved_torchrl_agent(runs, name, tmp_path):
    """`keepaway-bench eval run=<folder>`: the saved network, frozen, on the evaluation fields (twice: the same)."""
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        assert main(["eval", f"run={runs[name][0]}", "episodes=6", "progress=false", f"out={out}"]) == 0
    meta = json.loads((outs[0] / "run.json").read_text())
    assert meta["status"] == "complete" and meta["algorithm"] == name and meta["config"]["algorithm"]["name"] == name
    assert (outs[0] / "episodes.kwy").read_bytes() == (outs[1] / "episodes.kwy").read_bytes()
    assert len(pd.read_parquet(outs[0] / "episodes.parquet")) == 6
