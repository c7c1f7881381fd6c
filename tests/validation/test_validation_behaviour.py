"""The behaviour statistics of issue 15 (validation/behaviour.py) and the policies suite of ``keepaway-bench
validate``: statistics of constructed episodes, of a real game's excerpt kept in tests/data, the simulated
side's logs against play_fields, bad options; with KEEPAWAY_RCSS_PREFIX a short real game end to end."""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.sim.native_policy import POLICY_ALWAYS_HOLD
from keepaway_bench.cli import main
from keepaway_bench.experiment.evaluate import play_fields
from keepaway_bench.sim.params import BALL_DECAY, KICKABLE_R
from keepaway_bench.task import ConfigError
from keepaway_bench.validation import behaviour as bh
from keepaway_bench.validation.validate import cell_task, validate

DATA = Path(__file__).parents[1] / "data"
PREFIX = os.environ.get("KEEPAWAY_RCSS_PREFIX")


def _trace(ball, keepers, takers, durations, reasons):
    ball = np.asarray(ball, dtype=float)
    T = len(ball)
    starts = np.cumsum([0, *durations[:-1]])
    eps = pd.DataFrame({"episode": np.arange(1, len(durations) + 1), "start": starts,
                        "end": starts + np.asarray(durations), "duration": durations, "reason": reasons})
    return bh.Trace("constructed", np.arange(T), ball, np.asarray(keepers, float), np.asarray(takers, float), eps)


def _still(n, x, y):
    p = np.zeros((n, 6))
    p[:, 0], p[:, 1] = x, y
    return p


def test_a_constructed_pass_and_a_taker_possession():
    # keepers K0 (0, 0), K1 (10, 0) nearest to K0, K2 (0, 12); takers far until the last frames
    T = 14
    keepers = np.stack([np.array([[0, 0, 0, 0, 0, 0], [10, 0, 0, 0, 0, 0], [0, 12, 0, 0, 0, 0]], float)] * T)
    takers = np.stack([np.array([[5, 8, 0, 0, 0, 0], [-8, -8, 0, 0, 0, 0]], float)] * T)
    ball = np.zeros((T, 4))
    ball[0] = [0.5, 0, 0, 0]  # K0 holds (0.5 m)
    ball[1] = [0.5, 0, 0, 0]
    v = 1.0
    for f in range(2, 11):  # kicked at frame 1: rolls to K1 at 1 m/cycle, no decay needed for the rule
        ball[f] = [0.5 + v * (f - 1), 0, v * BALL_DECAY, 0]
    ball[10, :2] = [9.5, 0]  # within K1's kickable distance from frame 10
    ball[11] = [9.5, 0, 0, 0]
    takers[12:, 0, :2] = [9.5, 0.3]  # a taker reaches the ball at frame 12, nearer it than K1
    ball[12:] = [9.5, 0, 0, 0]
    tr = _trace(ball, keepers, takers, [T], ["t"])
    st = bh.episode_stats([tr], ["g"])
    e = st.episodes.iloc[0]
    assert e["duration"] == T and e["passes"] == 1 and e["first_taker"] == 12
    p = st.passes.iloc[0]
    assert p["travel"] == 10 - 1 and p["receiver_rank"] == 0  # K1 is K0's nearest teammate
    assert p["pass_speed"] == pytest.approx(BALL_DECAY)
    # kicks: K0's at frame 1 (the ball gains 1 m/cycle, then only decays) and K1's stop at frame 10
    holder, _ = bh._holders(ball, np.concatenate([keepers, takers], axis=1))
    assert list(np.flatnonzero(bh.kicked(ball, holder))) == [1, 10]
    assert st.episodes.iloc[0]["kicks"] == 2
    assert list(holder[:2]) == [0, 0] and holder[5] == -1 and list(holder[10:]) == [1, 1, 3, 3]
    assert np.allclose(st.hold_distance["g"], [0.5, 0.5])  # frames 0 -> 1 (K0) and 10 -> 11 (K1)
    assert len(st.taker_speed["g"]) == 2 * (T - 1) and st.taker_speed["g"].max() == 0
    assert not st.taker_turned["g"].any()



def test_holder_uses_the_kickable_distance():
    ball = np.array([[KICKABLE_R - 1e-9, 0, 0, 0], [KICKABLE_R + 1e-6, 0, 0, 0]])
    players = np.zeros((2, 1, 6))
    holder, d = bh._holders(ball, players)
    assert list(holder) == [0, -1] and d[1, 0] > KICKABLE_R


def test_the_real_excerpt_reads_and_its_statistics_are_fixed():
    # tests/data/real_hold360: episodes 1-5 of a real game (always_hold, 360 degrees), cut by validate.excerpt_rcg
    tr = bh.read_trace(DATA / "real_hold360.rcg.gz", DATA / "real_hold360.kwy")
    assert list(tr.episodes["episode"]) == [2, 3, 4, 5] and tr.keepers.shape == (159, 3, 6)
    # a game logs an episode or so past the ones it was asked for before it is stopped: game.json's count
    assert list(bh.read_trace(DATA / "real_hold360.rcg.gz", DATA / "real_hold360.kwy", episodes=2).episodes["episode"]) == [2, 3]
    assert bh.kick_detection([tr]) == {"precision": 1.0, "recall": 65 / 77, "detected": 65, "logged": 77}
    st = bh.episode_stats([tr], ["g1"])
    assert list(st.episodes["duration"]) == [25, 30, 21, 61]
    assert list(st.episodes["first_taker"]) == [21, 23, 17, 27]  # episode 5 went out after a taker touched it
    assert list(st.episodes["passes"]) == [0, 0, 0, 1] and list(st.episodes["kicks"]) == [16, 16, 3, 30]
    assert st.passes.iloc[0]["travel"] == 11 and st.passes.iloc[0]["receiver_rank"] == 1
    assert len(st.kick_speed["g1"]) == 65 and st.kick_speed["g1"].sum() == pytest.approx(34.18376, abs=1e-4)
    assert len(st.taker_speed["g1"]) == 2 * (25 + 30 + 21 + 61 - 4)  # every frame but the reset layouts
    assert len(st.taker_turned["g1"]) == len(st.taker_speed["g1"]) and st.taker_turned["g1"].sum() == 55


def test_a_half_written_line_after_the_kept_episodes_does_not_count(tmp_path):
    """A real game is stopped while the server writes its log: the line it was writing is cut. The trace
    reads the log only to the end of the last kept episode, so it still reads; read_rcg of the whole log
    refuses the cut line."""
    import gzip

    from keepaway_bench.render.rcg import RcgError, read_rcg

    lines = gzip.decompress((DATA / "real_hold360.rcg.gz").read_bytes()).splitlines(keepends=True)
    last_show = next(ln for ln in reversed(lines) if ln.startswith(b"(show "))
    cut = tmp_path / "cut.rcg"
    cut.write_bytes(b"".join(lines) + last_show.replace(b"(show 158 ", b"(show 159 ")[: len(last_show) // 2])
    tr = bh.read_trace(cut, DATA / "real_hold360.kwy", episodes=2)
    assert list(tr.episodes["episode"]) == [2, 3]
    assert tr.keepers.shape[0] < 159  # only the shows up to the first one after episode 3's end were read
    with pytest.raises(RcgError, match=r"cut.rcg:\d+: truncated line"):
        read_rcg(cut)


def test_a_log_without_an_episode_s_frames_is_refused(tmp_path):
    kwy = tmp_path / "k.kwy"
    lines = (DATA / "real_hold360.kwy").read_text().splitlines()
    kwy.write_text("\n".join(lines + ["6\t159\t200\t41\to"]) + "\n")  # the excerpt ends at cycle 158
    with pytest.raises(bh.TraceError, match="episode 6 .* has 0 complete frames of 41"):
        bh.read_trace(DATA / "real_hold360.rcg.gz", kwy)


def test_ks_distance():
    a, b = np.arange(20) * 0.5, np.arange(15) * 0.7 + 1
    d, p = bh.ks_distance(a, b)
    assert d == pytest.approx(1 / 6) and 0.9 < p <= 1
    d, p = bh.ks_distance(np.zeros(50), np.ones(50))
    assert d == 1 and p < 1e-9
    assert bh.ks_distance(a, a) == (0.0, 1.0)


def test_the_simulated_logs_hold_the_episodes_an_evaluation_plays(tmp_path):
    task = cell_task("hold360")
    run = bh.simulate(task, POLICY_ALWAYS_HOLD, 7, 3, 5, tmp_path)
    traces = [bh.read_trace(p, p.with_suffix(".kwy"), drop_first=False) for p in run.paths]
    ref = play_fields(task, 5, 7, 3, policy=POLICY_ALWAYS_HOLD)
    assert [list(t.episodes["duration"]) for t in traces] == [[e.duration for e in f] for f in ref]
    assert [list(t.episodes["reason"]) for t in traces] == [[e.reason for e in f] for f in ref]
    assert run.cycles == sum(e.duration for f in ref for e in f)
    again = bh.simulate(task, POLICY_ALWAYS_HOLD, 7, 3, 5, tmp_path / "again")
    assert [p.read_bytes() for p in again.paths] == [p.read_bytes() for p in run.paths]  # same seed, same logs


def _real_folder(tmp_path: Path, cell: str = "hold360", **game) -> Path:
    real = tmp_path / "real"
    g = real / f"{cell}-g1"
    g.mkdir(parents=True)
    shutil.copy(DATA / "real_hold360.rcg.gz", g / "keepaway.rcg.gz")
    shutil.copy(DATA / "real_hold360.kwy", g / "keepaway.kwy")
    info = {"keepers": 3, "takers": 2, "length": 20, "width": 20, "keeper_policy": "hold", "taker_policy": "hand",
            "vision": 360, "cycles_per_s": 300.0, **game}
    (g / "game.json").write_text(json.dumps(info))
    return real


def test_validate_policies_from_a_game_folder(tmp_path):
    real = _real_folder(tmp_path)
    out = validate(["suite=policies", f"real={real}", "cells=hold360", "games=1", "fields=2", "excerpt=2",
                    f"out={tmp_path / 'v'}"])
    rows = pd.read_csv(out / "policies.csv")
    assert len(rows) == 11 and set(rows["cell"]) == {"hold360"}
    length = rows[rows["quantity"] == "episode length"].iloc[0]
    assert length["real"] == pytest.approx(np.mean([2.5, 3.0, 2.1, 6.1])) and length["n_real"] == 4
    assert length["n_sim"] == 4  # as many simulated episodes as real ones, over 2 fields
    rec = json.loads((out / "validate.json").read_text())
    assert rec["policies"]["hold360"]["real_cycles_per_s"] == [300.0]
    assert rec["policies"]["hold360"]["sim_recording_cycles_per_s"] > 0 and rec["policies"]["hold360"]["sim_cycles_per_s"] > 0
    assert "the simulator" in (out / "policies.md").read_text() and "300 cycles/s" in (out / "policies.md").read_text()
    assert (out / "histograms" / "hold360.png").stat().st_size > 1000
    assert sorted(p.name for p in (out / "sim" / "hold360").iterdir()) == ["field0-excerpt.rcg.gz", "field0.kwy",
                                                                           "field1.kwy"]
    kwy = tmp_path / "first3.kwy"  # the excerpt holds the shows of the first 2 kept episodes: 2 and 3
    kwy.write_text("".join((DATA / "real_hold360.kwy").read_text().splitlines(keepends=True)[:-2]))
    ex = bh.read_trace(out / "real" / "hold360-g1" / "keepaway-excerpt.rcg.gz", kwy)
    assert list(ex.episodes["episode"]) == [2, 3] and (ex.cycles[0], ex.cycles[-1]) == (22, 76)
    assert "keepaway-bench validate suite=policies" in (out / "policies.md").read_text()
    assert not any(p.name.startswith(".v.tmp") for p in tmp_path.iterdir())


@pytest.mark.parametrize("args, match", [
    (["suite=fast"], "suite: 'fast' is unknown; allowed: physics, policies, all"),
    (["suite=policies"], "out: required"),
    (["suite=policies", "cells=hand45"], "cells: 'hand45' is unknown"),
    (["suite=policies", "games=0"], "validate: games: 0 is not allowed; allowed: integers >= 1"),
    (["suite=policies", "cells=hold360"], "rcss: required to play the games that real=.* lacks: hold360-g1"),
    (["suite=physics"], "rcss: required for suite=physics"),
    (["suite=policies", "rcss=/nonexistent"], "rcss: /nonexistent/bin/rcssserver is missing"),
    (["suite=policies", "colour=red"], "'colour=red' is not allowed"),
    (["suite=policies", "version=2"], r"version: 2 is unknown; allowed: 0, 1"),
])
def test_validate_bad_options_are_one_line_errors(tmp_path, args, match):
    if not any(a.startswith("out=") for a in args) and args != ["suite=policies"]:
        args = [*args, f"out={tmp_path / 'v'}"]
    with pytest.raises(ConfigError, match=match):
        validate(args)
    assert not (tmp_path / "v").exists() and not list(tmp_path.glob(".v.tmp*"))


def test_validate_refuses_a_game_of_another_configuration(tmp_path, capsys):
    real = _real_folder(tmp_path, vision=90)
    code = main(["validate", "suite=policies", f"real={real}", "cells=hold360", "games=1", f"out={tmp_path / 'v'}"])
    assert code == 2
    assert "was played with vision=90 (cell hold360 needs 360)" in capsys.readouterr().err
    assert not (tmp_path / "v").exists()


def test_validate_refuses_an_existing_out(tmp_path):
    (tmp_path / "v").mkdir()
    with pytest.raises(ConfigError, match="exists; give a new folder"):
        validate(["suite=policies", f"out={tmp_path / 'v'}"])


@pytest.mark.skipif(not PREFIX, reason="KEEPAWAY_RCSS_PREFIX not set (the real server is not built in CI)")
def test_validate_plays_a_short_real_game(tmp_path):
    out = validate(["suite=policies", f"rcss={PREFIX}", "cells=rand90", "games=1", "episodes=5", "fields=2",
                    f"out={tmp_path / 'v'}"])
    game = json.loads((out / "real" / "rand90-g1" / "game.json").read_text())
    assert game["episodes"] == 5 and game["illegal_commands"] == 0 and game["vision"] == 90
    rows = pd.read_csv(out / "policies.csv")
    assert rows[rows["quantity"] == "episode length"].iloc[0]["n_real"] == 5
