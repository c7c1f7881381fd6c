"""Issue 19: a framework learner killed at a checkpoint and resumed gives the uninterrupted run's episodes,
evaluations and final network (docs/training.md, "Resume")."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest
import torch

from keepaway_bench.cli import main
from keepaway_bench.experiment import train as train_mod

FRAMEWORK = ["dqn", "ppo", "torchrl_dqn", "torchrl_ppo", "ippo", "mappo"]
EVERY = ["checkpoint_every_sim_hours=0.005", "eval_every_sim_hours=0.008", "eval_episodes=3"]


def _killed_at_second_checkpoint(monkeypatch, train_tiny, out, name):
    """Train ``name`` as train_tiny does, killed (KeyboardInterrupt, exit 130) right after its second
    checkpoint is written."""
    original = train_mod.write_checkpoint
    calls = {"n": 0}

    def write_then_die(folder, fill):
        original(folder, fill)
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(train_mod, "write_checkpoint", write_then_die)
    with pytest.raises(AssertionError):  # train_tiny asserts exit code 0; a killed run exits 130
        train_tiny(out, name, *EVERY, hours=0.02)
    monkeypatch.setattr(train_mod, "write_checkpoint", original)
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"


@pytest.mark.parametrize("name", FRAMEWORK)
def test_a_framework_learner_killed_at_a_checkpoint_resumes_exactly(tmp_path, monkeypatch, train_tiny, name):
    whole = train_tiny(tmp_path / "whole", name, *EVERY, hours=0.02)
    killed = tmp_path / "killed"
    _killed_at_second_checkpoint(monkeypatch, train_tiny, killed, name)
    state = json.loads((killed / "checkpoint" / "state.json").read_text())
    done = pd.read_parquet(whole / "episodes.parquet")
    assert 0 < state["episodes"] < len(done) and state["decisions"] > 0

    assert main(["train", f"resume={killed}", "progress=false"]) == 0
    assert (killed / "episodes.kwy").read_bytes() == (whole / "episodes.kwy").read_bytes()
    cols = ["episode", "start", "end", "duration", "reason", "sim_hours"]
    pd.testing.assert_frame_equal(pd.read_parquet(killed / "episodes.parquet")[cols], done[cols])
    pd.testing.assert_frame_equal(pd.read_parquet(killed / "evaluations.parquet"),
                                  pd.read_parquet(whole / "evaluations.parquet"))
    a = torch.load(killed / "checkpoint" / "policy.pt", weights_only=True)
    b = torch.load(whole / "checkpoint" / "policy.pt", weights_only=True)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    meta = {k: json.loads((f / "run.json").read_text()) for k, f in (("killed", killed), ("whole", whole))}
    assert meta["killed"]["decisions"] == meta["whole"]["decisions"] and meta["killed"]["resumed_at"]


@pytest.fixture(scope="module")
def killed_runs(tmp_path_factory, train_tiny):
    """dqn and torchrl_dqn runs killed right after their second checkpoint (for the bad-input tests)."""
    root = tmp_path_factory.mktemp("killed")
    runs = {}
    with pytest.MonkeyPatch.context() as mp:
        for name in ("dqn", "torchrl_dqn"):
            runs[name] = root / name
            _killed_at_second_checkpoint(mp, train_tiny, runs[name], name)
    return runs


def _files(run):
    return {p.relative_to(run).as_posix(): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


def _refused(run, capsys, message):
    """resume= of ``run`` exits 2 with one line holding ``message`` and changes no file."""
    before = _files(run)
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert _files(run) == before


@pytest.mark.parametrize("name, damage, message", [
    ("dqn", lambda ck: (ck / "train_state.npz").write_bytes(b"not an npz"), "train_state.npz is missing or corrupt"),
    ("dqn", lambda ck: (ck / "train_state.pt").write_bytes(b"not a zip"), "train_state.pt is missing or corrupt"),
    ("torchrl_dqn", lambda ck: (ck / "train_state.json").write_text("[1, 2]"), "holds training state of another format"),
    ("dqn", lambda ck: (ck / "train_state.json").unlink(), "holds the trained agent only, no training state"),
])
def test_resume_refuses_a_damaged_training_state(tmp_path, capsys, killed_runs, name, damage, message):
    run = tmp_path / "run"
    shutil.copytree(killed_runs[name], run)
    _rewrite_out(run)
    damage(run / "checkpoint")
    _refused(run, capsys, message)


def test_resume_refuses_another_learners_training_state(tmp_path, capsys, killed_runs):
    """A torchrl_dqn run's train_state.* in a dqn run's checkpoint: one line, nothing changed."""
    run = tmp_path / "run"
    shutil.copytree(killed_runs["dqn"], run)
    _rewrite_out(run)
    for f in ("train_state.pt", "train_state.npz", "train_state.json"):
        shutil.copy(killed_runs["torchrl_dqn"] / "checkpoint" / f, run / "checkpoint" / f)
    _refused(run, capsys, "train_state.json is the training state of 'torchrl_dqn', not of this 'dqn' run")


def test_resume_refuses_a_training_state_of_other_arrays(tmp_path, capsys, killed_runs):
    """A readable train_state.npz whose arrays are not the ones train_state.json records (one cut short)."""
    run = tmp_path / "run"
    shutil.copytree(killed_runs["dqn"], run)
    _rewrite_out(run)
    path = run / "checkpoint" / "train_state.npz"
    with np.load(path) as f:
        arrays = {k: f[k] for k in f.files}
    arrays["buffer_rewards"] = arrays["buffer_rewards"][:10]
    np.savez(path, **arrays)
    _refused(run, capsys, "training state is not what train_state.json records (arrays buffer_rewards differs)")


def _rewrite_out(run):
    """A copied run folder's own out= (run.json and state.json name the folder the run was made in)."""
    for path in (run / "run.json", run / "checkpoint" / "state.json"):
        meta = json.loads(path.read_text())
        meta["config"]["out"] = str(run)
        path.write_text(json.dumps(meta))


def test_a_pickle_payload_in_a_training_state_never_runs(tmp_path, capsys, killed_runs):
    """train_state.pt is read weights-only: a pickled object planted there is refused, never run."""
    import pathlib
    import pickle

    class Payload:
        def __reduce__(self):
            return (pathlib.Path.touch, (tmp_path / "pwned",))

    run = tmp_path / "run"
    shutil.copytree(killed_runs["dqn"], run)
    _rewrite_out(run)
    (run / "checkpoint" / "train_state.pt").write_bytes(pickle.dumps(Payload()))
    _refused(run, capsys, "train_state.pt is missing or corrupt (UnpicklingError")
    assert not (tmp_path / "pwned").exists()
