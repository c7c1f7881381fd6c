"""Episode replays (keepaway-bench render): re-simulated episodes match the run's records; the GIF and the
self-contained HTML player show the field, keepers, takers and ball (the HTML in headless Chromium)."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from keepaway_bench.cli import main
from keepaway_bench.render import capture, scene
from keepaway_bench.task import ConfigError

CHROMIUM = "/usr/bin/chromium"
EVAL_RUNS = ("handcoded_full", "random_unrestricted", "handcoded_full_python", "sarsa_trained", "handcoded_pymunk")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("render_runs")
    common = ["episodes=3", "progress=false"]
    out = {
        "handcoded_full": ["eval", "algorithm=handcoded", "task.perception=full"],
        "random_unrestricted": ["eval", "algorithm=random", "task.perception=unrestricted"],  # native path
        "handcoded_full_python": ["eval", "algorithm=handcoded", "task.perception=full", "native=false"],
        "handcoded_pymunk": ["eval", "algorithm=handcoded", "task.perception=unrestricted", "task.physics=pymunk"],
    }
    for name, args in out.items():
        assert main([*args, *common, f"out={d / name}"]) == 0
    assert main(["train", "algorithm=sarsa", "task.perception=full", "budget.sim_hours=0.01", "progress=false",
                 f"out={d / 'train'}"]) == 0
    assert main(["eval", f"run={d / 'train'}", *common, f"out={d / 'sarsa_trained'}"]) == 0
    return {name: d / name for name in (*out, "train", "sarsa_trained")}


def parquet_row(run_dir, k):
    return pd.read_parquet(Path(run_dir) / "episodes.parquet").iloc[k - 1]


def same(a, b):
    return (a.episode == b.episode and np.array_equal(a.cycles, b.cycles) and np.array_equal(a.players, b.players)
            and np.array_equal(a.ball, b.ball) and a.decisions == b.decisions)


@pytest.mark.parametrize("name", EVAL_RUNS)
def test_capture_reproduces_the_recorded_episode(runs, name):
    meta = json.loads((runs[name] / "run.json").read_text())
    r = capture(runs[name], 2)
    row = parquet_row(runs[name], 2)
    ep = r.episode
    # 3 episodes on 3 fields: episode 2 is field 1's first, replayed alone on that field's own clock
    assert (row["field"], row["field_episode"]) == (1, 1)
    assert (ep.number, ep.start, ep.duration, ep.reason) == (2, 0, row["duration"], row["reason"])
    assert r.source["path"] == meta["path"] and r.source["first_field"] == meta["first_field"] + 1
    # frame i: the state at the start of cycle start + i (frame 0 the reset layout); no terminal frame
    assert r.frames == ep.duration
    assert np.array_equal(r.cycles, np.arange(ep.start, ep.end))
    P = r.task.keepers + r.task.takers
    assert r.players.shape == (ep.duration, P, 6) and r.ball.shape == (ep.duration, 4)
    hl, hw = r.task.length / 2, r.task.width / 2
    # the referee judged the ball inside the region after every cycle but the last one
    assert (np.abs(r.ball[:, 0]) < hl).all() and (np.abs(r.ball[:, 1]) < hw).all()
    assert (np.abs(r.players[:, :, 0]) < hl + 5).all() and (np.abs(r.players[:, :, 1]) < hw + 5).all()
    # frame 0 is the reset layout (§6.3): ball 4 m from a corner, at rest
    assert np.allclose(r.ball[0], [-hl + 4, -hw + 4, 0, 0])
    assert len(r.decisions) >= 1
    n = r.task.keepers
    for d in r.decisions:
        assert ep.start <= d.cycle < ep.end and 0 <= d.keeper < n and 0 <= d.action < n
        if d.action == 0:  # a pass's receiver: -1 only where the episode ended before the kick
            assert d.receiver == -1
        assert d.receiver != d.keeper
    assert same(r, capture(runs[name], 2))  # deterministic


def test_native_and_python_paths_replay_the_same_frames(runs):
    a, b = capture(runs["handcoded_full"], 3), capture(runs["handcoded_full_python"], 3)
    assert a.source["path"] == "native" and b.source["path"] == "python"
    assert same(a, b)
    assert any(d.action > 0 and d.receiver >= 0 for d in a.decisions)  # a pass with its receiver


def test_train_run_replays_its_agents_on_the_evaluation_fields(runs):
    # the train run's evaluations: eval_episodes=100 on 20 fields, 5 a field, so its episode 6 is field 1's
    # first; so is episode 2 of `keepaway-bench eval run=<train folder> episodes=3` (3 fields, 1 a field)
    r = capture(runs["train"], 6)
    row = parquet_row(runs["sarsa_trained"], 2)
    assert (r.episode.number, r.episode.duration, r.episode.reason) == (6, row["duration"], row["reason"])
    assert r.record is None and r.source["command"] == "train"
    e = capture(runs["sarsa_trained"], 2)
    assert e.source["first_field"] == r.source["first_field"] == 2**30 + 1
    assert (r.episode.start, r.episode.end) == (e.episode.start, e.episode.end)
    assert np.array_equal(r.players, e.players) and np.array_equal(r.ball, e.ball) and r.decisions == e.decisions


def test_a_changed_record_is_detected(runs, tmp_path):
    d = tmp_path / "copy"
    shutil.copytree(runs["handcoded_full"], d)
    df = pd.read_parquet(d / "episodes.parquet")
    df.loc[1, "end"] += 1
    df.loc[1, "duration"] += 1
    df.to_parquet(d / "episodes.parquet", index=False)
    with pytest.raises(ConfigError, match="episode 2 replays as"):
        capture(d, 2)
    capture(d, 1)  # the other rows still match


def count(im, colour, tol=2):
    a = np.asarray(im.convert("RGB"), dtype=np.int16)
    return int((np.abs(a - np.array(colour, dtype=np.int16)).max(axis=2) <= tol).sum())


def test_gif(runs, tmp_path, capsys):
    out = tmp_path / "sub" / "ep2.gif"
    assert main(["render", f"run={runs['random_unrestricted']}", "episode=2", f"out={out}", "fps=10"]) == 0
    assert "wrote" in capsys.readouterr().out
    r = capture(runs["random_unrestricted"], 2)
    with Image.open(out) as im:
        assert im.format == "GIF" and im.is_animated and im.n_frames == r.frames
        assert im.info["duration"] == 100  # fps=10: one cycle per 100 ms, real time
        im.seek(0)
        first = im.convert("RGB")
    assert count(first, scene.FIELD, 0) > 50_000
    assert count(first, scene.KEEPER, 0) > 100 * r.task.keepers
    assert count(first, scene.TAKER, 0) > 100 * r.task.takers
    assert count(first, scene.BALL, 0) > 10
    with Image.open(out) as im:  # a decision's frame: the deciding keeper ringed in the highlight colour
        im.seek(r.decisions[0].cycle - r.episode.start)
        assert count(im.convert("RGB"), scene.HIGHLIGHT, 0) > 30
    assert [p.name for p in out.parent.iterdir()] == ["ep2.gif"]  # no temporary file left


def _html(runs, tmp_path):
    out = tmp_path / "ep2.html"
    assert main(["render", f"run={runs['handcoded_full']}", "episode=2", f"out={out}"]) == 0
    return out


def test_html_is_self_contained_with_the_frames(runs, tmp_path):
    out = _html(runs, tmp_path)
    text = out.read_text(encoding="utf-8")
    assert "<canvas" in text
    assert not re.search(r"<(script|link|img|iframe)[^>]*(src|href)=", text)
    assert "http://" not in text and "https://" not in text and "//cdn" not in text
    m = re.search(r'<script type="application/json" id="replay-data">(.*?)</script>', text, re.S)
    data = json.loads(m.group(1))
    r = capture(runs["handcoded_full"], 2)
    row = parquet_row(runs["handcoded_full"], 2)
    assert len(data["players"]) == len(data["ball"]) == len(data["cycles"]) == r.frames == row["duration"]
    assert (data["episode"]["start"], data["episode"]["end"], data["episode"]["reason"]) == (
        r.episode.start, r.episode.end, row["reason"])  # the field's own clock
    assert len(data["players"][0]) == 3 * (r.task.keepers + r.task.takers)
    assert len(data["decisions"]) == len(r.decisions)


def test_html_draws_in_headless_chromium(runs, tmp_path):
    if not os.access(CHROMIUM, os.X_OK):
        if os.environ.get("KEEPAWAY_REQUIRE_CHROMIUM") == "1":
            pytest.fail(f"{CHROMIUM} is missing and KEEPAWAY_REQUIRE_CHROMIUM=1")
        pytest.skip(f"{CHROMIUM} is missing (set KEEPAWAY_REQUIRE_CHROMIUM=1 to make this a failure)")
    out = _html(runs, tmp_path)
    shot = tmp_path / "shot.png"
    profile = tmp_path / "profile"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={profile}", "--window-size=900,700", "--virtual-time-budget=2000",
           f"--screenshot={shot}", out.resolve().as_uri()]

    def screenshot(url):
        shot.unlink(missing_ok=True)
        p = subprocess.run([*cmd[:-1], url], capture_output=True, text=True, timeout=120)
        assert p.returncode == 0 and shot.exists(), p.stderr[-2000:]
        with Image.open(shot) as im:
            im = im.convert("RGB")
        a = np.asarray(im, dtype=np.int16)
        bg = (np.abs(a - np.array(scene.BACKGROUND)).max(axis=2) <= 2)  # the canvas's pitch: only on the canvas
        ys, xs = np.nonzero(bg)
        assert len(ys) > 10_000, "the canvas was not drawn"
        return im.crop((xs.min(), ys.min(), xs.max() + 1, ys.max() + 1))

    canvas = screenshot(cmd[-1])  # playing from frame 1
    assert count(canvas, scene.FIELD) > 50_000
    assert count(canvas, scene.KEEPER) > 100 * 3
    assert count(canvas, scene.TAKER) > 100 * 2
    assert count(canvas, scene.BALL) > 5
    r = capture(runs["handcoded_full"], 2)
    k = r.decisions[0].cycle - r.episode.start + 1
    canvas = screenshot(f"{cmd[-1]}#frame={k}")  # paused at the first decision: the keeper ringed
    assert count(canvas, scene.HIGHLIGHT) > 30
    assert count(canvas, scene.KEEPER) > 100 * 3 and count(canvas, scene.TAKER) > 100 * 2


def test_bad_input_is_a_one_line_error_and_writes_nothing(runs, tmp_path, capsys):
    ev = runs["handcoded_full"]
    (tmp_path / "not_a_run").mkdir()
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "run.json").write_text('{"command": "bench", "config": {}}')
    cases = [
        ([f"run={tmp_path / 'not_a_run'}"], "run:"),
        ([f"run={tmp_path / 'bench'}"], "run:"),
        ([f"run={ev}", "episode=4"], "episode:"),
        ([f"run={ev}", "episode=0"], "episode:"),
        ([f"run={ev}", "episode=two"], "episode:"),
        ([f"run={runs['train']}", "episode=101"], "episode:"),  # beyond the train run's eval_episodes
        ([f"run={ev}", "fps=0"], "fps:"),
    ]
    for i, (args, field) in enumerate(cases):
        out = tmp_path / f"out{i}.gif"
        assert main(["render", *args, f"out={out}"]) == 2, args
        err = capsys.readouterr().err
        assert err.startswith(f"error: {field}") and err.count("\n") == 1 and "allowed" in err, err
        assert not out.exists()
    for bad in ("x.png", "x", "x.gif.tmp"):
        assert main(["render", f"run={ev}", f"out={tmp_path / bad}"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: out:") and ".gif" in err and ".html" in err, err
        assert not (tmp_path / bad).exists()
    assert main(["render", f"run={ev}", f"out={tmp_path / 'x.gif'}", "speed=2"]) == 2
    assert "allowed: run=, episode=, out=, fps=" in capsys.readouterr().err
    with pytest.raises(ConfigError, match="episode:"):
        capture(ev, 99)
    leftovers = sorted(p.name for p in tmp_path.iterdir())
    assert leftovers == ["bench", "not_a_run"]
