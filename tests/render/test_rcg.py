"""rcssserver game logs (render/rcg.py): a rendered episode written as an rcg reads back as the replay's frames
within the printed precision; hand-written logs in the server's version 5 and 6 formats read exactly; bad
files are one-line errors naming the file and the line; ``keepaway-bench render out=x.rcg`` writes one."""

import dataclasses
import gzip
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from keepaway_bench.cli import main
from keepaway_bench.render import capture, read_rcg, write_rcg
from keepaway_bench.render.rcg import DPREC, PREC, RcgError, rcg_lines, server_params
from keepaway_bench.sim.params import PROFILE_VALUES
from keepaway_bench.task import TaskSpec

DATA = Path(__file__).parents[1] / "data"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("rcg_run") / "ev"
    assert main(["eval", "algorithm=handcoded", "task.perception=full", "episodes=2", "progress=false",
                 f"out={d}"]) == 0
    return d


@pytest.fixture(scope="module")
def replay(run):
    return capture(run, 1)


@pytest.mark.parametrize("name", ["ep.rcg", "ep.rcg.gz"])
def test_round_trip_of_a_rendered_episode(replay, tmp_path, name):
    path = write_rcg(tmp_path / name, replay)
    assert (path.read_bytes()[:2] == b"\x1f\x8b") == name.endswith(".gz")
    log = read_rcg(path)
    n, m = replay.task.keepers, replay.task.takers
    assert log.version == 6 and log.frames == replay.frames == replay.episode.duration
    assert np.array_equal(log.cycles, replay.cycles)
    assert list(log.playmode) == ["play_on"] * replay.frames
    assert log.playmodes == [(replay.episode.start, "play_on")]
    assert log.teams == [(replay.episode.start, "keepers", "takers", 0, 0)]
    assert list(log.side) == ["l"] * n + ["r"] * m and list(log.unum) == [*range(1, n + 1), *range(1, m + 1)]
    assert (log.state == 1).all() and (log.ptype == 0).all()
    # positions and velocities print Quantize(v, 0.0001), angles Quantize(v, 0.001)
    assert np.abs(log.ball - replay.ball).max() <= PREC / 2 + 1e-9
    assert np.abs(log.players[..., :4] - replay.players[..., :4]).max() <= PREC / 2 + 1e-9
    assert np.abs(log.players[..., 4:] - replay.players[..., 4:]).max() <= DPREC / 2 + 1e-9
    assert log.server_params["keepaway_length"] == replay.task.length
    assert log.server_params["ball_speed_max"] == PROFILE_VALUES[replay.task.profile][0]
    assert log.player_types[0]["player_size"] == 0.3
    assert "episode 1" in log.messages[0][2]
    # the printed values are a fixed point: writing what was read prints the same text
    again = dataclasses.replace(replay, players=log.players, ball=log.ball)
    assert rcg_lines(again) == rcg_lines(replay)


def test_hand_written_v6_log_reads_exact_values():
    log = read_rcg(DATA / "keepaway_v6.rcg")
    assert log.version == 6
    assert log.server_params == {"keepaway": 1, "keepaway_length": 20, "keepaway_width": 20, "ball_speed_max": 3,
                                 "game_log_dir": "./logs"}
    assert log.player_params == {"player_types": 18, "pt_max": 1}
    assert log.player_types[1] == {"player_speed_max": 1.05, "player_decay": 0.45, "kickable_margin": 0.75}
    assert np.array_equal(log.cycles, [1, 2, 2])  # a stopped play mode repeats the time
    assert list(log.playmode) == ["play_on", "play_on", "drop_ball"]
    assert log.playmodes == [(1, "play_on"), (2, "drop_ball")]
    assert log.teams == [(1, "keepers", "takers", 0, 0)]
    assert log.messages[0] == (0, 1, '(team_graphic_l (0 0 "8 8 1 1" "a c #FF0000"))')
    assert log.messages[1] == (2, 1, "(result 202612180800 keepers_0-vs-takers_0)")
    assert list(log.side) == ["l", "l", "r"] and list(log.unum) == [1, 2, 1] and list(log.ptype) == [0, 0, 1]
    assert np.array_equal(log.ball, [[-6, -6, 0, 0], [-5.8, -5.9, 0.188, 0.094], [0, 0, 0, 0]])
    # (l 1): the point-to pair of show 2 is not taken for body / neck
    assert np.array_equal(log.players[:2, 0], [[-9.1, -8.25, 0, 0, 45, 0], [-9.05, -8.2, 0.05, 0.05, 45, -20.5]])
    assert np.isnan(log.players[2, 0]).all()  # state 0: a slot not in the game (the server prints all 22)
    assert np.array_equal(log.players[1, 1], [8.0001, -7.9999, -0.0001, 0, 179.999, -90])
    assert np.isnan(log.players[[0, 2], 1]).all() and list(log.state[:, 1]) == [-1, 1, -1]  # (l 2) absent
    assert np.array_equal(log.players[:2, 2], [[-8.5, 8.5, 0, 0, -90.5, 10.125],
                                               [-8.45, 8.4, 0.05, -0.1, -90.5, 10.125]])
    assert list(log.state[:, 0]) == [1, 3, 0] and list(log.state[:, 2]) == [1, 1, -1]
    assert np.array_equal(log.stamina[0, 2], [7999.5, 0.9, 0.95, 130599])
    assert np.array_equal(log.team("r"), [2])
    assert list(log.counts[0, 2]) == [1, 2, 3, 0, 0, 4, 0, 0, 0, 0, 0, 0]  # (c ..): kick dash turn ..
    assert list(log.counts[1, 0]) == [1, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0]
    assert (log.counts[2, 0] == -1).all()  # the disabled slot's counts are not taken


@pytest.mark.parametrize("name", ["keepaway_v5.rcg", "keepaway_v6.rcg"])
def test_the_fast_show_parser_reads_what_the_full_parser_reads(name, monkeypatch):
    import keepaway_bench.render.rcg as rcg
    shows = [ln.strip() for ln in (DATA / name).read_text().splitlines() if ln.startswith("(show")]
    assert all(rcg._fast_show(ln, [], [], []) for ln in shows)  # the server's own layout takes the fast path
    fast = read_rcg(DATA / name)
    calls = []
    monkeypatch.setattr(rcg, "_fast_show", lambda *a: calls.append(1) or False)
    slow = read_rcg(DATA / name)
    assert calls  # the show lines went through the full parser this time
    for k in ("cycles", "ball", "players", "state", "stamina", "counts", "ptype", "unum", "side"):
        a, b = getattr(fast, k), getattr(slow, k)
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), k


def test_hand_written_v5_log_reads_exact_values():
    log = read_rcg(DATA / "keepaway_v5.rcg")  # no (fp ..), 11 counts
    assert log.version == 5 and log.server_params["keepaway_length"] == 25 and log.player_types == {}
    assert np.array_equal(log.cycles, [10]) and list(log.playmode) == ["play_on"]
    assert list(zip(log.side, log.unum)) == [("l", 1), ("r", 2)]
    assert np.array_equal(log.ball[0], [1.5, -2.25, 0.5, -0.25])
    assert np.array_equal(log.players[0], [[3, 4, 0.1, -0.2, 12.5, -45], [-3, -4, 0, 0, 180, 90]])
    assert np.array_equal(log.stamina[0, 0], [4000, 1, 1, -1])
    assert list(log.counts[0, 0]) == [*range(11), -1]  # 11 counts before version 6


def test_server_params_follow_the_profile():
    for profile in ("classic", "modern"):
        task = TaskSpec(profile=profile, length=25, width=15)
        sp = server_params(task)
        bsm, psm, dmin, krand, stuck = PROFILE_VALUES[profile]
        assert (sp["ball_speed_max"], sp["player_speed_max"], sp["min_dash_power"], sp["kick_rand"]) == (
            bsm, psm, dmin, krand)
        assert (sp["keepaway"], sp["keepaway_length"], sp["keepaway_width"]) == (1, 25, 15)
        assert (sp["ball_stuck_area"] > 0) == bool(stuck)


def _bad(tmp_path, name, data, gz=False):
    p = tmp_path / name
    p.write_bytes(gzip.compress(data) if gz else data)
    return p


def test_bad_input_is_a_one_line_error_naming_file_and_line(tmp_path):
    good = (DATA / "keepaway_v6.rcg").read_bytes()
    show = good.splitlines()[8]
    assert show.startswith(b"(show 1")
    cases = [
        ("text.rcg", b"hello world\n(show 1)\n", 1, "not an rcg"),
        ("empty.rcg", b"", 1, "not an rcg"),
        ("v7.rcg", b"ULG7\n", 1, "unknown game log version '7'"),
        ("v3.rcg", b"ULG\x03\x00\x01", 1, "binary game log version 3"),
        ("json.rcg", b'[\n{"version":"19.0.0"}\n]\n', 1, "JSON"),
        ("cut.rcg", b"ULG6\n(playmode 1 play_on)\n" + show[: len(show) // 2] + b"\n", 3, "truncated line"),
        ("cutmsg.rcg", b'ULG6\n(msg 1 1 "(result\n', 2, "(msg"),
        ("nan.rcg", b"ULG6\n" + show.replace(b"-9.1", b"-9.x") + b"\n", 2, "'-9.x' is not a number"),
        ("few.rcg", b"ULG6\n" + show.replace(b" 45 0 (v", b" 45 (v") + b"\n", 2, "7 values"),
        ("side.rcg", b"ULG6\n" + show.replace(b"((l 1)", b"((x 1)") + b"\n", 2, "side 'x'"),
        ("what.rcg", b"ULG6\n(server_param (a 1))\n(frobnicate 1)\n", 3, "unknown record (frobnicate"),
        ("back.rcg", b"ULG6\n" + show + b"\n" + show.replace(b"(show 1", b"(show 0") + b"\n", 3, "goes back"),
        ("cut.rcg.gz", gzip.compress(good)[:-40], None, "cannot be read"),
    ]
    for name, data, line, what in cases:
        p = _bad(tmp_path, name, data)
        with pytest.raises(RcgError) as e:
            read_rcg(p)
        msg = str(e.value)
        assert "\n" not in msg and what in msg, (name, msg)
        assert msg.startswith(f"{p}:{line}: " if line else f"{p}:"), (name, msg)
    with pytest.raises(RcgError, match="cannot be read"):
        read_rcg(tmp_path / "missing.rcg")


def test_render_cli_writes_an_rcg_the_reader_reads(run, tmp_path, capsys):
    row = pd.read_parquet(run / "episodes.parquet").iloc[1]
    for name in ("x.rcg", "x.rcg.gz"):
        out = tmp_path / name
        assert main(["render", f"run={run}", "episode=2", f"out={out}"]) == 0
        log = read_rcg(out)
        assert log.frames == row["duration"] and not np.isnan(log.players).any()
        assert log.messages and "episode 2" in log.messages[0][2]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.rcg", "x.rcg.gz"]  # no temporary files left
    capsys.readouterr()
    for bad in ("x.gz", "x.rcg.tmp", ".rcg"):
        assert main(["render", f"run={run}", f"out={tmp_path / bad}"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and all(s in err for s in (".gif", ".html", ".rcg", ".rcg.gz")), err
