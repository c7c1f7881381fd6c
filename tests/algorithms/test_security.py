"""Nothing a user may receive is unpickled (issue 14): a saved agent of a run folder is a weights-only
torch state dict (policy.pt) and a JSON (policy.json); SB3's model.zip, whose JSON holds cloudpickled
objects, is never opened. A pickle payload planted in a run folder is refused or ignored by every path
that loads saved agents (eval run=, train teammates=<run>, render run=) and never runs."""

import base64
import dataclasses
import json
import pathlib
import pickle
import shutil
import zipfile

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import torch  # noqa: E402

from keepaway_bench.algorithms.sb3 import SB3DQN, SB3PPO, DQNConfig, PPOConfig  # noqa: E402
from keepaway_bench.cli import main  # noqa: E402
from keepaway_bench.experiment.agents import load_agents  # noqa: E402
from keepaway_bench.task import ConfigError, TaskSpec  # noqa: E402

FULL = ["task.perception=full", "progress=false"]
TASK = TaskSpec(perception="full")
LEARNERS = {"dqn": (SB3DQN, DQNConfig(learning_starts=50, exploration_decisions=200, train_freq=2)),
            "ppo": (SB3PPO, PPOConfig(n_envs=2, n_steps=32, batch_size=32, n_epochs=2))}


class Payload:
    """Unpickling this object touches ``marker``: the proof that a loader ran code from a file."""

    def __init__(self, marker: pathlib.Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (pathlib.Path.touch, (pathlib.Path(self.marker),))


def plant_old_zip(folder: pathlib.Path, marker: pathlib.Path) -> None:
    """An old-style SB3 model.zip whose ``data`` JSON holds a cloudpickled payload as its lr_schedule
    (SB3's load unpickles every ``:serialized:`` entry while it reads the zip)."""
    import cloudpickle

    data = {"lr_schedule": {":type:": "<class 'function'>",
                            ":serialized:": base64.b64encode(cloudpickle.dumps(Payload(marker))).decode()}}
    with zipfile.ZipFile(folder / "model.zip", "w") as z:
        z.writestr("data", json.dumps(data))
        z.writestr("_stable_baselines3_version", "2.9.2")


@pytest.fixture(scope="module")
def runs(tmp_path_factory, train_tiny):
    """A tiny DQN and PPO run trained through the CLI."""
    root = tmp_path_factory.mktemp("security")
    return {name: train_tiny(root / name, name, seed=3) for name in ("dqn", "ppo")}


def _load_paths(run: pathlib.Path, tmp: pathlib.Path, capsys, tag: str) -> list[tuple[int, str]]:
    """(exit code, stderr) of eval run=, of train with the run as teammates and of render run=."""
    calls = [["eval", f"run={run}", "episodes=3", "progress=false", f"out={tmp / f'eval_{tag}'}"],
             ["train", "algorithm=sarsa", *FULL, "budget.sim_hours=0.005", f"teammates={run}",
              f"out={tmp / f'mates_{tag}'}"],
             ["render", f"run={run}", "episode=1", f"out={tmp / f'ep_{tag}.html'}"]]
    results = []
    for args in calls:
        code = main(args)
        results.append((code, capsys.readouterr().err))
    return results


def _assert_refused(results: list[tuple[int, str]], tmp: pathlib.Path, tag: str, text: str) -> None:
    for code, err in results:
        assert code == 2 and err.count("\n") == 1 and text in err, err
    assert not any(p.name.endswith(tag) or p.name == f"ep_{tag}.html" for p in tmp.iterdir())


@pytest.mark.parametrize("name", ["dqn", "ppo"])
def test_a_pickle_payload_in_a_saved_sb3_agent_never_runs(runs, tmp_path, capsys, name):
    marker = tmp_path / "pwned"
    run = tmp_path / "run"
    shutil.copytree(runs[name], run)
    ck = run / "checkpoint"
    # an old-style model.zip with a payload beside the saved agent: ignored, the agent plays
    plant_old_zip(ck, marker)
    codes = [code for code, _ in _load_paths(run, tmp_path, capsys, "zip")]
    assert not marker.exists()
    assert codes == [0, 0, 0] and (tmp_path / "ep_zip.html").exists()
    # policy.pt replaced by raw pickle bytes of the payload: refused (weights-only), never run
    (ck / "policy.pt").write_bytes(pickle.dumps(Payload(marker)))
    _assert_refused(_load_paths(run, tmp_path, capsys, "raw"), tmp_path, "raw",
                    f"{ck / 'policy.pt'} is missing or not a {name} network (UnpicklingError")
    # ... also when rendering an eval folder of the run (render loads the run's saved agent)
    assert main(["render", f"run={tmp_path / 'eval_zip'}", "episode=1", f"out={tmp_path / 'ev.html'}"]) == 2
    assert "UnpicklingError" in capsys.readouterr().err and not (tmp_path / "ev.html").exists()
    # ... by a torch.save'd payload (torch's zip format holding the pickled object)
    torch.save(Payload(marker), ck / "policy.pt")
    _assert_refused(_load_paths(run, tmp_path, capsys, "zipped"), tmp_path, "zipped", "UnpicklingError")
    # only the old model.zip left (a checkpoint of the format before): refused unopened
    (ck / "policy.pt").unlink()
    (ck / "policy.json").unlink()
    _assert_refused(_load_paths(run, tmp_path, capsys, "old"), tmp_path, "old",
                    f"{ck / 'model.zip'} is the old SB3 save format, which is not loaded because loading it unpickles")
    assert not marker.exists()


def test_a_pickle_payload_in_a_saved_torchrl_agent_never_runs(tmp_path, capsys, train_tiny):
    pytest.importorskip("torchrl")
    marker = tmp_path / "pwned"
    run = train_tiny(tmp_path / "run", "torchrl_dqn", seed=3)
    ck = run / "checkpoint"
    (ck / "policy.pt").write_bytes(pickle.dumps(Payload(marker)))
    _assert_refused(_load_paths(run, tmp_path, capsys, "raw"), tmp_path, "raw",
                    f"{ck / 'policy.pt'} is missing or not a torchrl_dqn network (UnpicklingError")
    assert not marker.exists()


class _Budget:
    """A train session of ``decisions`` decisions that records nothing (the learners' learn contract)."""

    def __init__(self, decisions: int) -> None:
        self.left = decisions

    def record(self, ep) -> None:
        return None

    def step(self, learner, decisions: int = 1) -> bool:
        self.left -= decisions
        return self.left > 0

    resume_state = None  # a new run
    logging = False  # train logger=none: no scalars (Session.logging)

    def safe_point(self, learner, train_state) -> None:
        return None  # no checkpoints


@pytest.fixture(scope="module")
def learned():
    """Each SB3 learner trained for 400 decisions, in memory (on one torch thread, as the runner)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield {name: cls.learn(TASK, cfg, 7, _Budget(400)) for name, (cls, cfg) in LEARNERS.items()}
    finally:
        torch.set_num_threads(threads)


def _outputs(learner, obs: np.ndarray) -> torch.Tensor:
    """The greedy network's outputs: Q-values (DQN) or action logits (PPO) of scaled observations."""
    from keepaway_bench.algorithms.common import feature_scale

    x = torch.from_numpy(obs / feature_scale(TASK))
    with torch.no_grad():
        if hasattr(learner.policy, "q_net"):
            return learner.policy.q_net(x)
        return learner.policy.get_distribution(x).distribution.logits


@pytest.mark.parametrize("name", ["dqn", "ppo"])
def test_a_saved_sb3_agent_loads_back_with_the_same_greedy_actions(learned, tmp_path, name):
    cls, cfg = LEARNERS[name]
    trained = learned[name]
    trained.save(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["policy.json", "policy.pt"]
    assert json.loads((tmp_path / "policy.json").read_text()) == {"algorithm": name, "n_features": 13,
                                                                  "n_actions": 3, "net_arch": [64, 64]}
    loaded = cls.load(tmp_path, TASK, cfg)
    a, b = trained.policy.state_dict(), loaded.policy.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    obs = np.random.default_rng(0).uniform(0.0, 40.0, (300, TASK.n_features)).astype(np.float32)
    assert torch.equal(_outputs(trained, obs), _outputs(loaded, obs))
    acts = [[agent.act(o) for o in obs] for agent in (trained.agents()[0], loaded.agents()[0])]
    assert acts[0] == acts[1] and len(acts[0]) == 300
    keepers = loaded.agents()
    assert len(keepers) == 3 and all(agent is keepers[0] for agent in keepers)  # one shared policy


def _write(folder: pathlib.Path, meta, weights) -> None:
    folder.mkdir(exist_ok=True)
    if isinstance(meta, bytes):
        (folder / "policy.json").write_bytes(meta)
    elif meta is not None:
        (folder / "policy.json").write_text(meta if isinstance(meta, str) else json.dumps(meta))
    if isinstance(weights, bytes):
        (folder / "policy.pt").write_bytes(weights)
    elif weights is not None:
        torch.save(weights, folder / "policy.pt")


@pytest.mark.parametrize("name", ["dqn", "ppo"])
def test_every_bad_saved_file_is_a_one_line_error_naming_it(learned, tmp_path, name):
    cls, cfg = LEARNERS[name]
    marker = tmp_path / "pwned"
    good = learned[name]
    meta = {"algorithm": name, "n_features": 13, "n_actions": 3, "net_arch": [64, 64]}
    weights = good.policy.state_dict()
    other = learned["ppo" if name == "dqn" else "dqn"].policy.state_dict()
    big = TaskSpec(keepers=4, takers=3, length=30, width=30, perception="full")
    other_task = cls.learn(big, cfg, 1, _Budget(1)).policy.state_dict()
    small = cls.learn(TASK, dataclasses.replace(cfg, net_arch=[32]), 1, _Budget(1)).policy.state_dict()
    j, w = "policy.json", "policy.pt"
    cases = [  # (policy.json, policy.pt, the file the error names, what it says)
        (None, weights, j, "is missing or corrupt (FileNotFoundError"),
        ("{not json", weights, j, "is missing or corrupt (JSONDecodeError"),
        (b"\xff\xfe", weights, j, "is missing or corrupt (UnicodeDecodeError"),
        ([1, 2], weights, j, "is corrupt (keys list; expected algorithm, n_features, n_actions, net_arch)"),
        ({k: v for k, v in meta.items() if k != "net_arch"}, weights, j, "is corrupt (keys ['algorithm', 'n_actions'"),
        ({**meta, "extra": 1}, weights, j, "is corrupt (keys ['algorithm', 'extra'"),
        ({**meta, "algorithm": 5}, weights, j, "is corrupt (algorithm: 5; allowed: a name)"),
        ({**meta, "n_features": "13"}, weights, j, "is corrupt (n_features: '13'; allowed: an integer >= 1)"),
        ({**meta, "n_actions": True}, weights, j, "is corrupt (n_actions: True; allowed: an integer >= 1)"),
        ({**meta, "net_arch": "64"}, weights, j, "is corrupt (net_arch: '64'; allowed: a list of layer sizes >= 1)"),
        ({**meta, "net_arch": [64, 0]}, weights, j, "is corrupt (net_arch: [64, 0]"),
        ({**meta, "algorithm": "torchrl_dqn"}, weights, j, f"holds a 'torchrl_dqn' agent, not '{name}'"),
        ({**meta, "n_features": 19, "n_actions": 4}, other_task, j,
         "was trained for another task (observations (19,), 4 actions); this task has (13,), 3"),
        ({**meta, "net_arch": [32]}, small, j, "has net_arch [32], the run's config [64, 64]"),
        (meta, None, w, f"is missing or not a {name} network (FileNotFoundError"),
        (meta, b"", w, f"is missing or not a {name} network"),
        (meta, b"PK\x03\x04 truncated", w, f"is missing or not a {name} network"),
        (meta, pickle.dumps(Payload(marker)), w, "(UnpicklingError: Weights only load failed"),
        (meta, Payload(marker), w, "(UnpicklingError: Weights only load failed"),
        (meta, [1, 2, 3], w, "(TypeError: Expected state_dict to be dict-like"),
        (meta, torch.zeros(3), w, "(TypeError: Expected state_dict to be dict-like"),
        (meta, other, w, "(RuntimeError: Error(s) in loading state_dict"),
        (meta, small, w, "(RuntimeError: Error(s) in loading state_dict"),
        (meta, other_task, w, "(RuntimeError: Error(s) in loading state_dict"),
        (meta, {k: "x" for k in weights}, w, f"is missing or not a {name} network"),
    ]
    for i, (m, wts, named, text) in enumerate(cases):
        folder = tmp_path / f"case{i}"
        _write(folder, m, wts)
        with pytest.raises(ConfigError) as e:
            cls.load(folder, TASK, cfg)
        message = str(e.value)
        assert message.startswith(f"run: {folder / named} ") and text in message, (i, message)
        assert "\n" not in message and len(message) < 400, (i, message)
    assert not marker.exists()
    # the old format: a model.zip and no policy.json, refused without being opened
    old = tmp_path / "old"
    old.mkdir()
    plant_old_zip(old, marker)
    with pytest.raises(ConfigError, match=r"model\.zip is the old SB3 save format, which is not loaded because "
                                          r"loading it unpickles .*; train the run again"):
        cls.load(old, TASK, cfg)
    assert not marker.exists()


def test_the_planted_zip_is_a_real_payload(tmp_path):
    """The old-format payload of these tests runs when SB3 itself loads it (what the loader avoids)."""
    from stable_baselines3.common.save_util import load_from_zip_file

    marker = tmp_path / "pwned"
    plant_old_zip(tmp_path, marker)
    try:
        load_from_zip_file(tmp_path / "model.zip", device="cpu")
    except Exception:  # whatever SB3 makes of the rest: the payload ran while it read the zip's JSON
        pass
    assert marker.exists()


def test_a_run_folder_loads_with_the_saved_agents_of_the_new_format(runs):
    for name, run in runs.items():
        files = sorted(p.name for p in (run / "checkpoint").iterdir())
        assert files == ["policy.json", "policy.pt", "state.json"]
        task, entry, agents, _ = load_agents(run)
        assert entry.name == name and len(agents) == task.keepers == 3


@pytest.mark.parametrize("name", ["ippo", "mappo"])
def test_a_pickle_payload_in_a_saved_multi_agent_actor_never_runs(tmp_path, capsys, train_tiny, name):
    pytest.importorskip("torchrl")
    marker = tmp_path / "pwned"
    run = train_tiny(tmp_path / "run", name, seed=3)
    ck = run / "checkpoint"
    for tag, plant in (("raw", lambda p: p.write_bytes(pickle.dumps(Payload(marker)))),
                       ("zipped", lambda p: torch.save(Payload(marker), p))):
        plant(ck / "policy.pt")
        _assert_refused(_load_paths(run, tmp_path, capsys, tag), tmp_path, tag,
                        f"{ck / 'policy.pt'} is missing or not a {name} network (UnpicklingError")
    assert not marker.exists()
