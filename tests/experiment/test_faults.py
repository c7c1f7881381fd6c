"""Faults of train/eval run folders (issue 14): edited checkpoints, refused resumes, two processes on one
folder, kills during a checkpoint write, SIGTERM, unwritable out=, runs in progress, progress output,
unbounded regions and parameters, folders without run.json."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.experiment import checkpoint as checkpoint_mod
from keepaway_bench.experiment import train as train_mod

TINY = ["task.perception=full", "algorithm=sarsa", "budget.sim_hours=null", "budget.episodes=120", "seed=3",
        "progress=false", "checkpoint_every_sim_hours=0.05", "eval_every_sim_hours=0.04", "eval_episodes=4"]


def _interrupt_after_checkpoint(monkeypatch, n: int = 2) -> None:
    """Trainer.checkpoint raises KeyboardInterrupt right after its n-th checkpoint (a kill there)."""
    original = train_mod.Trainer.checkpoint
    calls = {"n": 0}

    def checkpoint_then_die(self):
        original(self)
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt

    monkeypatch.setattr(train_mod.Trainer, "checkpoint", checkpoint_then_die)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A whole TINY run and one interrupted after its second checkpoint (made once, copied per test)."""
    root = tmp_path_factory.mktemp("runs")
    assert main(["train", *TINY, f"out={root / 'whole'}"]) == 0
    with pytest.MonkeyPatch.context() as mp:
        _interrupt_after_checkpoint(mp)
        assert main(["train", *TINY, f"out={root / 'killed'}"]) == 130
    return root


def _copy(runs: Path, name: str, to: Path) -> Path:
    shutil.copytree(runs / name, to / name)
    return to / name


def _edit_state(run: Path, **changes) -> None:
    path = run / "checkpoint" / "state.json"
    state = json.loads(path.read_text())
    for k, v in changes.items():
        if v is _DELETE:
            del state[k]
        else:
            state[k] = v
    path.write_text(json.dumps(state))


_DELETE = object()


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    return err


# -- 1: state.json is validated wherever it is read ------------------------------------------------
@pytest.mark.parametrize("changes,words", [
    ({"cycles": _DELETE}, "cycles is missing; allowed: integers >= 0"),
    ({"episodes": _DELETE}, "episodes is missing"),
    ({"next_checkpoint": _DELETE}, "next_checkpoint is missing"),
    ({"next_eval": _DELETE}, "next_eval is missing"),
    ({"config": _DELETE}, "config is missing"),
    ({"next_checkpoint": "abc"}, "next_checkpoint: 'abc' is not allowed; allowed: a number in (0, "),
    ({"next_checkpoint": -1.0}, "next_checkpoint: -1.0 is not allowed"),
    ({"next_checkpoint": 1e9}, "next_checkpoint: 1000000000.0 is not allowed"),
    ({"next_eval": None}, "next_eval: None is not allowed"),
    ({"cycles": -100}, "cycles: -100 is not allowed; allowed: integers >= 0"),
    ({"cycles": 1.5}, "cycles: 1.5 is not allowed"),
    ({"cycles": True}, "cycles: True is not allowed"),
    ({"decisions": "7"}, "decisions: '7' is not allowed"),
    ({"wall_s": float("nan")}, "wall_s: nan is not allowed; allowed: a finite number >= 0"),
    ({"task": 3}, "task: 3 is not allowed"),
    ({"episodes": 1}, "episodes: 1 is not allowed; allowed: "),
])
def test_resume_validates_every_field_of_state_json(runs, tmp_path, capsys, changes, words):
    run = _copy(runs, "killed", tmp_path)
    _edit_state(run, **changes)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    err = _one_line_error(capsys)
    assert "resume: " in err and "state.json: " + words in err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before


def test_resume_refuses_cycles_that_disagree_with_the_episodes(runs, tmp_path, capsys):
    run = _copy(runs, "killed", tmp_path)
    state = json.loads((run / "checkpoint" / "state.json").read_text())
    _edit_state(run, cycles=state["cycles"] + 100)
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert f"cycles: {state['cycles'] + 100} is not allowed; allowed: {state['cycles']} (where the last episode" \
        in _one_line_error(capsys)


@pytest.mark.parametrize("changes,words", [({"cycles": -100}, "cycles: -100 is not allowed"),
                                           ({"episodes": _DELETE}, "episodes is missing")])
def test_eval_run_validates_state_json(runs, tmp_path, capsys, changes, words):
    run = _copy(runs, "whole", tmp_path)
    _edit_state(run, **changes)
    assert main(["eval", f"run={run}", "episodes=2", "progress=false", f"out={tmp_path / 'e'}"]) == 2
    assert "run: " in (err := _one_line_error(capsys)) and words in err
    assert not (tmp_path / "e").exists()


# -- 4: a checkpoint write survives a kill at any point -------------------------------------------
class Killed(BaseException):
    """The process dies here."""


def _fill(version: int):
    def fill(tmp: Path) -> None:
        checkpoint_mod.write_json_atomic(tmp / "weights.json", {"w": [version] * 1000})
        checkpoint_mod.write_json_atomic(tmp / "state.json", {"version": version})
    return fill


def _version(ck: Path) -> int:
    """The version a checkpoint folder holds, checking that it is whole."""
    v = json.loads((ck / "state.json").read_text())["version"]
    assert json.loads((ck / "weights.json").read_text()) == {"w": [v] * 1000}
    return v


def _kill_at(mp, at: int) -> None:
    """Every file operation of a checkpoint write counts; the ``at``-th one (0-based) is not done: Killed."""
    count = {"n": 0}

    def wrap(fn):
        def op(*args, **kwargs):
            if count["n"] == at:
                raise Killed
            count["n"] += 1
            return fn(*args, **kwargs)
        return op

    for owner, name in ((os, "replace"), (os, "fsync"), (shutil, "rmtree"), (Path, "mkdir"), (Path, "unlink")):
        mp.setattr(owner, name, wrap(getattr(owner, name)))


def test_a_checkpoint_write_killed_at_any_point_leaves_the_newest_complete_checkpoint(tmp_path):
    states = set()
    at = 0
    while True:
        out = tmp_path / f"kill{at}"
        out.mkdir()
        checkpoint_mod.write_checkpoint(out, _fill(1))
        with pytest.MonkeyPatch.context() as mp:
            _kill_at(mp, at)
            try:
                checkpoint_mod.write_checkpoint(out, _fill(2))
                finished = True
            except Killed:
                finished = False
        states.add(tuple(sorted(p.name for p in out.iterdir())))
        found = checkpoint_mod.find_checkpoint(out)
        assert found is not None, f"kill at operation {at}: no checkpoint"
        v = _version(found)
        assert v == 2 or (v == 1 and not finished)
        # the recovery itself can be killed too: every state it passes through reads the same
        for at2 in range(12):
            copy = tmp_path / f"kill{at}-{at2}"
            shutil.copytree(out, copy)
            with pytest.MonkeyPatch.context() as mp:
                _kill_at(mp, at2)
                try:
                    checkpoint_mod.settle_checkpoint(copy)
                except Killed:
                    pass
            assert _version(checkpoint_mod.find_checkpoint(copy)) == v
        checkpoint_mod.settle_checkpoint(out)
        assert sorted(p.name for p in out.iterdir()) == ["checkpoint"]
        assert sorted(p.name for p in (out / "checkpoint").iterdir()) == ["state.json", "weights.json"]
        assert _version(out / "checkpoint") == v
        checkpoint_mod.write_checkpoint(out, _fill(3))
        assert _version(out / "checkpoint") == 3 and sorted(p.name for p in out.iterdir()) == ["checkpoint"]
        if finished:
            break
        at += 1
    # the kill of issue 14 was among them: between the two renames, checkpoint/ missing
    assert ("checkpoint.old", "checkpoint.tmp") in states and at > 5


def test_a_run_killed_between_the_renames_of_a_checkpoint_resumes_exactly(runs, tmp_path, monkeypatch):
    killed = tmp_path / "killed"
    replace, renames = os.replace, {"n": 0}

    def replace_and_die(src, dst):
        if Path(src).name == "checkpoint.tmp":
            renames["n"] += 1
            if renames["n"] == 2:  # the second checkpoint: checkpoint/ is already checkpoint.old/
                raise KeyboardInterrupt
        return replace(src, dst)

    monkeypatch.setattr(os, "replace", replace_and_die)
    assert main(["train", *TINY, f"out={killed}"]) == 130
    monkeypatch.setattr(os, "replace", replace)
    assert not (killed / "checkpoint").exists() and (killed / "checkpoint.old").is_dir()
    assert main(["train", f"resume={killed}", "progress=false"]) == 0
    whole = runs / "whole"
    assert (killed / "episodes.kwy").read_bytes() == (whole / "episodes.kwy").read_bytes()
    cols = ["episode", "start", "end", "duration", "reason", "sim_hours"]
    pd.testing.assert_frame_equal(pd.read_parquet(killed / "episodes.parquet")[cols],
                                  pd.read_parquet(whole / "episodes.parquet")[cols])
    assert sorted(p.name for p in killed.iterdir() if p.name.startswith("checkpoint")) == ["checkpoint"]


# -- 2: a refused resume writes nothing; a complete run has nothing to resume ------------------------
def test_a_refused_resume_leaves_run_json_byte_identical(runs, tmp_path, capsys):
    run = _copy(runs, "killed", tmp_path)
    kwy = run / "episodes.kwy"
    kwy.write_bytes(kwy.read_bytes()[:300])  # cut inside the first episodes
    before = (run / "run.json").read_bytes()
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert "not the .kwy log of this task with" in _one_line_error(capsys)
    assert (run / "run.json").read_bytes() == before and not (run / ".lock").exists()


def test_resume_of_a_complete_run_is_refused_and_writes_nothing(runs, tmp_path, capsys):
    run = _copy(runs, "whole", tmp_path)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert f"error: resume: {run} is complete; nothing to resume\n" == capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == before


# -- 3: a run folder is locked while a process writes it --------------------------------------------
@pytest.fixture
def holder():
    """Another process that holds a folder's lock until it is killed: holder(folder) -> its Popen."""
    procs = []

    def hold(folder: Path) -> subprocess.Popen:
        code = ("import sys; from pathlib import Path; from keepaway_bench.experiment.run_folder import FolderLock; "
                "FolderLock(Path(sys.argv[1])); print('locked', flush=True); sys.stdin.read()")
        p = subprocess.Popen([sys.executable, "-c", code, str(folder)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True)
        procs.append(p)
        assert p.stdout.readline() == "locked\n"
        return p

    yield hold
    for p in procs:
        p.kill()
        p.wait()


def test_a_folder_in_use_is_refused_for_resume_train_and_eval(runs, tmp_path, capsys, holder):
    run = _copy(runs, "killed", tmp_path)
    before = {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()}
    other = holder(run)
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert _one_line_error(capsys) == f"error: run folder {run} is in use by another process (pid {other.pid})\n"
    empty = tmp_path / "empty"
    empty.mkdir()
    holder(empty)
    for argv in (["train", *TINY], ["eval", "algorithm=random", "episodes=2", "progress=false"]):
        assert main([*argv, f"out={empty}"]) == 2
        assert "is in use by another process (pid " in _one_line_error(capsys)
    assert sorted(p.name for p in empty.iterdir()) == [".lock"]
    # once the other process is killed its stale .lock is taken over
    other.kill()
    other.wait()
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.is_file()} == {**before, ".lock": f"{other.pid}\n".encode()}
    assert main(["train", f"resume={run}", "progress=false"]) == 0
    assert json.loads((run / "run.json").read_text())["status"] == "complete" and not (run / ".lock").exists()


def test_a_stale_lock_alone_does_not_make_a_folder_non_empty(tmp_path):
    out = tmp_path / "e"
    out.mkdir()
    (out / ".lock").write_text("12345\n")  # left by a killed process
    assert main(["eval", "algorithm=random", "episodes=2", "progress=false", f"out={out}"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["episodes.kwy", "episodes.parquet", "run.json"]


def test_two_resumes_of_one_folder_one_is_refused(runs, tmp_path, capsys):
    """Issue 14's crash: two `train resume=` on one folder; the second now stops at the lock, the
    first (held inside its restore until the second has tried) completes."""
    run = _copy(runs, "killed", tmp_path)
    code = ("import sys; from keepaway_bench.experiment import train; from keepaway_bench.cli import main; "
            "restore = train.Trainer.restore; "
            "train.Trainer.restore = lambda self: (print('restoring', flush=True), sys.stdin.readline(), restore(self)); "
            "sys.exit(main(sys.argv[1:]))")
    first = subprocess.Popen([sys.executable, "-c", code, "train", f"resume={run}", "progress=false"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert first.stdout.readline() == "restoring\n"
    assert main(["train", f"resume={run}", "progress=false"]) == 2
    assert _one_line_error(capsys) == f"error: run folder {run} is in use by another process (pid {first.pid})\n"
    out, err = first.communicate("go\n", timeout=600)
    assert first.returncode == 0, err
    meta = json.loads((run / "run.json").read_text())
    assert meta["status"] == "complete" and len(meta["resumed_at"]) == 1 and not (run / ".lock").exists()


# -- 5: SIGTERM is an interrupt: exit 143, the run marked, the checkpoint resumable -----------------
def _terminate_when(argv: list[str], ready) -> subprocess.CompletedProcess:
    """Run the CLI in a process and send it SIGTERM once ``ready()`` holds."""
    p = subprocess.Popen([sys.executable, "-m", "keepaway_bench.cli", *argv], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not ready() and p.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert p.poll() is None, "the run ended before it could be terminated"
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=300)
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def test_sigterm_during_train_exits_143_marks_the_run_and_resume_continues(tmp_path):
    out = tmp_path / "run"
    slow = ["task.perception=full", "algorithm=sarsa", "budget.sim_hours=null", "budget.episodes=400", "seed=3",
            "progress=false", "checkpoint_every_sim_hours=0.02", "fused=false"]  # per decision in Python: slow
    done = _terminate_when(["train", *slow, f"out={out}"], lambda: (out / "checkpoint").is_dir())
    assert done.returncode == 143, done.stderr
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "interrupted" and meta["error"] == "Terminated: SIGTERM"
    assert not (out / ".lock").exists()
    assert main(["train", f"resume={out}", "progress=false"]) == 0
    meta = json.loads((out / "run.json").read_text())
    assert meta["status"] == "complete" and meta["episodes"] == 400 and len(meta["resumed_at"]) == 1
    assert len(pd.read_parquet(out / "episodes.parquet")) == 400


def test_sigterm_during_eval_exits_143_and_marks_the_run(tmp_path):
    out = tmp_path / "e"
    argv = ["eval", "algorithm=handcoded", "native=false", "episodes=5000", "progress=false", f"out={out}"]
    done = _terminate_when(argv, lambda: (out / "run.json").exists())
    assert done.returncode == 143, done.stderr
    assert json.loads((out / "run.json").read_text())["status"] == "interrupted"


def test_the_sigterm_handler_is_there_only_during_a_run():
    from keepaway_bench.experiment.run_folder import Terminated, sigterm_interrupts

    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(Terminated) as e, sigterm_interrupts():
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)
    assert e.value.exit_code == 143 and isinstance(e.value, KeyboardInterrupt)
    assert signal.getsignal(signal.SIGTERM) == before


# -- 6: unwritable out=, out= a file, task=null: one line naming the field -------------------------
def test_out_on_a_read_only_folder_is_one_line(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        probe = ro / "probe"
        try:
            probe.write_text("")
            probe.unlink()
            pytest.skip("running as root: a read-only folder is still writable")
        except PermissionError:
            pass
        for out in (ro, ro / "sub"):
            assert main(["eval", "algorithm=random", "episodes=2", "progress=false", f"out={out}"]) == 2
            assert "error: out: cannot " in _one_line_error(capsys)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o700)


@pytest.mark.parametrize("where", ["folder", "sub"])
def test_out_where_writing_is_denied_is_one_line_also_as_root(tmp_path, capsys, monkeypatch, where):
    """The read-only folder of the test above for a user (root) that may write anywhere: the calls
    that create the folder or its lock file are denied."""
    from keepaway_bench.experiment import run_folder

    folder = tmp_path / "ro"
    folder.mkdir()

    def denied(original):
        def call(path, *args, **kwargs):
            if Path(path).is_relative_to(folder):
                raise PermissionError(13, "Permission denied")
            return original(path, *args, **kwargs)
        return call

    if where == "folder":
        monkeypatch.setattr(run_folder.os, "open", denied(os.open))
        out, words = folder, f"error: out: cannot write into {str(folder)!r} (Permission denied)\n"
    else:
        monkeypatch.setattr(Path, "mkdir", denied(Path.mkdir))
        out, words = folder / "sub", f"error: out: cannot create {str(folder / 'sub')!r} (Permission denied)\n"
    assert main(["eval", "algorithm=random", "episodes=2", "progress=false", f"out={out}"]) == 2
    assert _one_line_error(capsys) == words
    assert list(folder.iterdir()) == []


@pytest.mark.parametrize("target", ["file", "under_a_file"])
def test_out_on_a_file_is_one_line(tmp_path, capsys, target):
    f = tmp_path / "f.txt"
    f.write_text("keep me")
    out = f if target == "file" else f / "run"
    assert main(["eval", "algorithm=random", "episodes=2", "progress=false", f"out={out}"]) == 2
    assert "error: out: " in _one_line_error(capsys)
    assert f.read_text() == "keep me"


def test_task_null_is_one_line():
    from keepaway_bench.experiment.evaluate import run_eval
    from keepaway_bench.task import ConfigError

    with pytest.raises(ConfigError, match=r"^task: None is not allowed; allowed: a task configuration"):
        run_eval({"task": None, "algorithm": {"name": "random"}, "episodes": 2, "seed": 0, "fields": None})


# -- 7: eval run= of a run that is not complete says so and records what it evaluated ---------------
def test_eval_of_a_run_in_progress_warns_and_records_the_checkpoint(runs, tmp_path, capsys):
    run = _copy(runs, "killed", tmp_path)
    meta = json.loads((run / "run.json").read_text())
    (run / "run.json").write_text(json.dumps({**meta, "status": "running"}))  # killed -9: still "running"
    state = json.loads((run / "checkpoint" / "state.json").read_text())
    out = tmp_path / "e"
    assert main(["eval", f"run={run}", "episodes=4", "progress=false", f"out={out}"]) == 0
    err = capsys.readouterr().err
    hours = state["cycles"] / 36000
    assert err == (f"warning: run: {run} is running, not complete; evaluating its checkpoint/ at {hours:.4g} "
                   f"simulated hours ({state['episodes']} episodes)\n")
    trained = json.loads((out / "run.json").read_text())["trained"]
    assert trained["status"] == "running" and trained["checkpoint"] == "checkpoint"
    assert trained["sim_hours"] == hours and trained["episodes"] == state["episodes"]
    assert main(["eval", f"run={runs / 'whole'}", "episodes=4", "progress=false", f"out={tmp_path / 'w'}"]) == 0
    assert capsys.readouterr().err == ""


# -- 8: progress: a line before compiling, no tqdm warning, the last evaluation at the end ----------
def test_the_compile_notice_is_one_line_before_a_cold_run(tmp_path, capsys, monkeypatch):
    from keepaway_bench.experiment import evaluate

    monkeypatch.setattr(evaluate, "compiled", lambda kernels: False)
    assert main(["train", *TINY, "budget.episodes=5", "progress=true", f"out={tmp_path / 'cold'}"]) == 0
    err = capsys.readouterr().err
    assert err.startswith(evaluate.COMPILE_NOTICE + "\n") and err.count(evaluate.COMPILE_NOTICE) == 1
    monkeypatch.setattr(evaluate, "compiled", lambda kernels: True)
    assert main(["train", *TINY, "budget.episodes=5", "progress=true", f"out={tmp_path / 'warm'}"]) == 0
    assert evaluate.COMPILE_NOTICE not in capsys.readouterr().err
    assert main(["train", *TINY, "budget.episodes=5", f"out={tmp_path / 'quiet'}"]) == 0  # progress=false
    monkeypatch.setattr(evaluate, "compiled", lambda kernels: False)
    assert capsys.readouterr().err == ""


def test_compiled_looks_for_the_kernels_in_numbas_cache(tmp_path, monkeypatch):
    import numba

    from keepaway_bench.experiment.evaluate import compiled

    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert not compiled(["engine._advance_serial"])
    (tmp_path / "sim_0123").mkdir()
    (tmp_path / "sim_0123" / "engine._advance_serial-192.py311.nbi").write_bytes(b"")
    assert compiled(["engine._advance_serial"]) and not compiled(["engine._advance_serial", "fused._run"])


def test_the_bar_clock_starts_at_the_first_episode(tmp_path):
    import io

    from tqdm import tqdm

    from keepaway_bench.experiment.evaluate import restart_clock

    bar = tqdm(total=10.0, file=io.StringIO())
    bar.update(0.5)
    bar.start_t -= 60  # a minute of compilation
    restart_clock(bar)
    assert bar.n == 0.5 and bar.format_dict["elapsed"] < 5
    bar.close()


def test_a_train_with_a_bar_ends_without_a_tqdm_warning(tmp_path, capsys):
    import warnings

    from tqdm import TqdmWarning

    args = [a for a in TINY if not a.startswith(("budget.", "progress"))]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert main(["train", *args, "budget.sim_hours=0.02", "progress=true", f"out={tmp_path / 'r'}"]) == 0
    assert not [w for w in caught if issubclass(w.category, TqdmWarning)], [str(w.message) for w in caught]
    assert "0.02/0.02 sim h" in capsys.readouterr().err


def test_a_budget_that_ends_on_an_evaluation_point_is_evaluated_at_the_end(tmp_path, monkeypatch):
    """sim_hours=10, eval_every_sim_hours=5: evaluations at 5 and at 10 (hours scaled down: 360 cycles
    an hour, the generic loop, whose on_episode decides alone)."""
    monkeypatch.setattr(train_mod, "CYCLES_PER_HOUR", 360)
    out = tmp_path / "r"
    assert main(["train", "task.perception=full", "algorithm=sarsa", "budget.sim_hours=10", "seed=1", "fused=false",
                 "progress=false", "checkpoint_every_sim_hours=5", "eval_every_sim_hours=5", "eval_episodes=2",
                 "eval_fields=1", f"out={out}"]) == 0
    hours = pd.read_parquet(out / "evaluations.parquet").groupby("evaluation")["sim_hours"].first().tolist()
    episodes = pd.read_parquet(out / "episodes.parquet")
    assert len(hours) == 2 and 5 <= hours[0] < 10 <= hours[1] == episodes["sim_hours"].iloc[-1]
    assert json.loads((out / "run.json").read_text())["last_evaluation"]["sim_hours"] == hours[1]


def test_due_points_absorb_float_accumulation():
    assert 0.1 + 0.1 + 0.1 > 0.3 and train_mod.due(0.3, 0.1 + 0.1 + 0.1) and train_mod.due(10.0, 5.0 + 5.0)
    assert not train_mod.due(10800 / 36000 - 1 / 36000, 0.1 + 0.1 + 0.1)  # one cycle before: not due


# -- 9: regions and parameters that never end an episode or are not numbers are refused ------------
@pytest.mark.parametrize("args,words", [
    (["task.length=1e9"], "task.length: 1000000000.0 is not allowed; allowed: a number in (8, 105] metres"),
    (["task.width=69"], "task.width: 69.0 is not allowed; allowed: a number in (8, 68] metres"),
    (["task.width=inf"], "task.width: inf is not allowed"),
    (["algorithm.alpha=inf"], "algorithm.alpha: inf is out of range; allowed: a number > 0"),
    (["algorithm.alpha=nan"], "algorithm.alpha: nan is out of range"),
    (["algorithm.random_range=inf", "algorithm.state_vars=all+rand2"], "algorithm.random_range: inf is out of range"),
    (["budget.sim_hours=nan"], "budget.sim_hours: nan is not allowed; allowed: a finite number > 0"),
    (["budget.sim_hours=inf"], "budget.sim_hours: inf is not allowed"),
    (["checkpoint_every_sim_hours=nan"], "checkpoint_every_sim_hours: nan is not allowed"),
    (["eval_every_sim_hours=inf"], "eval_every_sim_hours: inf is not allowed; allowed: a finite number > 0 or null"),
])
def test_train_refuses_unbounded_and_non_finite_values(tmp_path, capsys, args, words):
    out = tmp_path / "run"
    assert main(["train", "algorithm=sarsa", "progress=false", f"out={out}", *args]) == 2
    assert words in _one_line_error(capsys) and not out.exists()


@pytest.mark.parametrize("args,words", [
    (["algorithm.hold_distance=nan"], "algorithm.hold_distance: nan is out of range; allowed: a finite number > 0"),
    (["algorithm.hold_distance=-3"], "algorithm.hold_distance: -3 is out of range"),
    (["algorithm.dist_weight=0"], "algorithm.dist_weight: 0 is out of range"),
    (["algorithm.hold_score=inf"], "algorithm.hold_score: inf is out of range; allowed: a finite number\n"),
    (["task.length=200", "task.width=200"], "task.length: 200.0 is not allowed"),
])
def test_eval_refuses_bad_hand_coded_parameters_and_regions(tmp_path, capsys, args, words):
    out = tmp_path / "e"
    assert main(["eval", "algorithm=handcoded", "episodes=2", "progress=false", f"out={out}", *args]) == 2
    assert words in _one_line_error(capsys) and not out.exists()


def test_the_largest_region_and_a_tuned_table_with_nan():
    from keepaway_bench.algorithms.baselines import HandCodedTunedConfig
    from keepaway_bench.task import ConfigError, TaskSpec

    task = TaskSpec(length=105, width=68)
    assert task.task_id == "3v2-105x68"
    bad = HandCodedTunedConfig(params={task.name: {"hold_distance": float("nan"), "dist_weight": 4, "hold_score": 90}})
    with pytest.raises(ConfigError, match=rf"^algorithm\.params\.{task.name}\.hold_distance: nan is out of range"):
        bad.for_task(task)


# -- 10: a folder with run-folder files but no run.json is listed as excluded -----------------------
def test_leaderboard_lists_a_run_folder_without_run_json_as_excluded(runs, tmp_path, capsys):
    from keepaway_bench.analysis.leaderboard import main as leaderboard_main

    kept = _copy(runs, "whole", tmp_path)
    for name, keep in (("no_meta", "episodes.parquet"), ("kwy_only", "episodes.kwy"), ("ck_only", "checkpoint")):
        lost = _copy(runs, "whole", tmp_path / name)
        for p in lost.iterdir():
            if p.name != keep:
                shutil.rmtree(p) if p.is_dir() else p.unlink()
    (tmp_path / "notes").mkdir()  # a folder without run-folder files is no run
    (tmp_path / "notes" / "readme.txt").write_text("nothing here")
    assert leaderboard_main([str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    for name in ("no_meta", "kwy_only", "ck_only"):
        assert f"- `{tmp_path / name / 'whole'}`: no run.json\n" in out
        assert f"warning: {tmp_path / name / 'whole'}: run-folder files but no run.json; run skipped\n" in err
    assert "notes" not in out and f"`{kept}`" not in out and "| sarsa |" in out


def test_a_rerun_does_not_delete_a_folder_another_process_writes(tmp_path, holder):
    """Resumed sweeps, fidelity and train's nested runs delete an incomplete folder to start it
    again; remove_run_folder refuses while the folder's lock is held, and deletes it once free."""
    from keepaway_bench.experiment.run_folder import remove_run_folder
    from keepaway_bench.task import ConfigError

    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "run.json").write_text('{"status": "running"}')
    other = holder(folder)
    with pytest.raises(ConfigError, match=rf"^run folder {folder} is in use by another process \(pid {other.pid}\)$"):
        remove_run_folder(folder)
    assert (folder / "run.json").exists()
    other.kill()
    other.wait()
    remove_run_folder(folder)
    assert not folder.exists()
    remove_run_folder(folder)  # an absent folder is nothing to do
