"""The real-server tooling of issue 15: the say-buffer edit, command lines, error paths, and (with
KEEPAWAY_RCSS_PREFIX naming a built prefix) a few episodes on the real rcssserver."""
from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import pytest

from keepaway_bench.experiment.records import read_kwy
from keepaway_bench.validation import build as vbuild
from keepaway_bench.validation.server import (
    GameError, _alive, kept_durations, play_real, player_command, server_command,
)
from keepaway_bench.stats import normal_mean_ci

PREFIX = os.environ.get("KEEPAWAY_RCSS_PREFIX")
needs_server = pytest.mark.skipif(not PREFIX, reason="KEEPAWAY_RCSS_PREFIX not set (the real server is not built in CI)")
needs_unshare = pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0,
                                   reason="unshare -n needs root")

# the lines of keepaway-0.6 the say-buffer fix edits, as they stand in tjpalmer/keepaway
SYNTHETIC = {
    "KeepawayPlayer.cc": ("          char strMsg[MAX_SAY_MSG];\n          makeSayMessage( soc, strMsg );\n"
                          "  strcpy( strMsg, myencoder.getEncodedStr().c_str() );\n"),
    "WorldModel.h": "  char          m_strCommunicate[MAX_SAY_MSG];/*!< string for communicating  */\n",
    "WorldModel.cc": "  strncpy( m_strCommunicate, str, MAX_SAY_MSG );\n",
    "ActHandler.cc": ("  char strComm[MAX_SAY_MSG];\n  strcpy( strComm, WM->getCommunicationString() );\n"
                      "  if( strlen( strComm ) != 0 )\n"),
}


def _player_tree(d: Path, files: dict[str, str]) -> Path:
    d.mkdir()
    for name, text in files.items():
        (d / name).write_text(text)
    return d


def test_say_fix_grows_buffers_and_terminates(tmp_path):
    d = _player_tree(tmp_path / "player", SYNTHETIC)
    assert vbuild.apply_say_fix(d) == sorted(SYNTHETIC)
    kp = (d / "KeepawayPlayer.cc").read_text()
    assert "char strMsg[MAX_SAY_MSG + 1];" in kp
    assert "strncpy( strMsg, myencoder.getEncodedStr().c_str(), MAX_SAY_MSG ); strMsg[MAX_SAY_MSG] = '\\0';" in kp
    assert "strcpy( strMsg" not in kp
    assert "char m_strCommunicate[MAX_SAY_MSG + 1];/*!<" in (d / "WorldModel.h").read_text()
    assert "m_strCommunicate[MAX_SAY_MSG] = '\\0';" in (d / "WorldModel.cc").read_text()
    ah = (d / "ActHandler.cc").read_text()
    assert "char strComm[MAX_SAY_MSG + 1];" in ah and "strComm[MAX_SAY_MSG] = '\\0';" in ah
    assert "strcpy( strComm" not in ah and ah.endswith("  if( strlen( strComm ) != 0 )\n")


def test_say_fix_fails_loudly_and_writes_nothing_when_text_differs(tmp_path):
    files = dict(SYNTHETIC, **{"ActHandler.cc": "  char strComm[MAX_SAY_MSG + 1];\n"})  # already edited
    d = _player_tree(tmp_path / "player", files)
    with pytest.raises(vbuild.BuildError, match=r"ActHandler\.cc: expected exactly one match .* found 0"):
        vbuild.apply_say_fix(d)
    for name, text in files.items():  # no file half-edited
        assert (d / name).read_text() == text
    twice = SYNTHETIC["WorldModel.cc"] * 2
    with pytest.raises(vbuild.BuildError, match="found 2"):
        vbuild.apply_edits(twice, vbuild.SAY_FIX["WorldModel.cc"], "WorldModel.cc")


@pytest.mark.parametrize("argv, message", [
    (["out=/y"], "server: missing prefix=DIR; required: prefix=DIR, out=DIR"),
    (["prefix=/x", "out=/y", "colour=red"], "server: 'colour=red' is not allowed; allowed: prefix=, out=, keepers="),
    (["prefix=/x", "out=/y", "episodes=0"], "server: episodes: 0 is not allowed; allowed: integers >= 1"),
    (["prefix=/x", "out=/y", "rcg=maybe"], "server: rcg: 'maybe' is not allowed; allowed: true, false"),
    (["prefix=/x", "out=/y", "length=-5"], "server: length: '-5' is not allowed; allowed: a finite number > 0"),
])
def test_server_command_line_errors_are_one_line_and_play_nothing(tmp_path, capsys, argv, message):
    from keepaway_bench.validation.server import main as server_main

    assert server_main([a.replace("/y", str(tmp_path / "out")) for a in argv]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"error: {message}") and err.count("\n") == 1 and not (tmp_path / "out").exists()


def test_build_errors_are_one_line(tmp_path, capsys, monkeypatch):
    assert vbuild.main([f"server_src={tmp_path / 'none'}", f"player_src={tmp_path}", f"prefix={tmp_path / 'p'}"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a folder" in err
    (tmp_path / "srv").mkdir()
    assert vbuild.main([f"server_src={tmp_path / 'srv'}", f"player_src={tmp_path}", f"prefix={tmp_path / 'p'}"]) == 1
    assert "not an rcssserver source tree" in capsys.readouterr().err
    assert vbuild.main(["server_src=x"]) == 1 and "missing player_src" in capsys.readouterr().err
    assert vbuild.main(["server_src=x", "player_src=y", "prefix=z", "stock=yes"]) == 1
    assert capsys.readouterr().err == "error: build: stock: 'yes' is not allowed; allowed: true, false\n"
    srv = tmp_path / "srv"
    (srv / "CMakeLists.txt").write_text("project(RCSSServer VERSION 19.0.0)\n")
    check_tools = vbuild.check_tools
    monkeypatch.setattr(vbuild, "check_tools", lambda: None)
    with pytest.raises(vbuild.BuildError, match="not a keepaway player source tree"):
        vbuild.build(srv, tmp_path / "srv", tmp_path / "p")
    ply = _player_tree(tmp_path / "ka", {"KeepawayPlayer.cc": "", "Makefile": ""})
    with pytest.raises(vbuild.BuildError, match=r"server=false needs .*/p/bin/rcssserver"):
        vbuild.build(srv, ply, tmp_path / "p", server=False)
    monkeypatch.setattr(vbuild.shutil, "which", lambda t: None if t in ("flex", "bison") else "/usr/bin/" + t)
    with pytest.raises(vbuild.BuildError, match=r"missing build tools: flex, bison.*apt-get install bison flex"):
        check_tools()


def test_server_command_is_keepaway_sh():
    cmd = server_command("/p/bin/rcssserver", length=20, width=25, vision=360, port=5800, log_dir="/logs")
    assert cmd == [
        "/p/bin/rcssserver", "server::port=5800", "server::coach_port=5801", "server::olcoach_port=5802",
        "server::half_time=-1", "server::forbid_kick_off_offside=0", "server::use_offside=0",
        "server::stamina_inc_max=3500", "server::synch_mode=1", "server::synch_offset=80",
        "server::keepaway=1", "server::keepaway_start=8", "server::keepaway_width=25", "server::keepaway_length=20",
        "server::keepaway_logging=1", "server::keepaway_log_dir=/logs", "server::keepaway_log_fixed=1",
        "server::keepaway_log_fixed_name=keepaway", "server::game_logging=1", "server::text_logging=0",
        "server::game_log_dir=/logs", "server::game_log_compression=0", "server::game_log_version=5",
        "server::game_log_fixed=1", "server::game_log_fixed_name=keepaway", "server::visible_angle=360",
        "server::coach=0",
    ]
    narrow = server_command("s", vision=90, rcg=False)
    assert not any("visible_angle" in a for a in narrow) and "server::game_logging=0" in narrow
    assert not any("game_log_dir" in a for a in narrow)
    with pytest.raises(ValueError, match="digit"):
        server_command("s", log_name="2games")
    with pytest.raises(ValueError, match="vision"):
        server_command("s", vision=180)
    assert player_command("kp", "takers", keepers=4, takers=3, port=6000, policy="hand") == [
        "kp", "-p", "6000", "-k", "4", "-j", "3", "-x", "-1", "-y", "-1", "-t", "takers", "-e", "0", "-q", "hand"]


def test_kwy_statistics_drop_episode_one(tmp_path):
    p = tmp_path / "g.kwy"
    p.write_text("# Keepers: 3\n# Takers:  2\n# Region:  20 x 20\n1\t0\t2\t2\to\n2\t2\t102\t100\tt\n"
                 "3\t102\t302\t200\to\n4\t302\t312\t10\tt\n")
    assert kept_durations(p, 2).tolist() == [100, 200]
    m, ci = normal_mean_ci(kept_durations(p, 2) / 10)
    assert m == pytest.approx(15.0) and ci == pytest.approx(1.96 * 7.0710678 / 2 ** 0.5, rel=1e-6)


def test_missing_binary(tmp_path):
    (tmp_path / "prefix" / "bin").mkdir(parents=True)
    with pytest.raises(GameError, match=r"missing binary: .*rcssserver, .*keepaway_player; build with"):
        play_real(tmp_path / "prefix", out=tmp_path / "out", episodes=1)
    assert not (tmp_path / "out").exists()


PLAYER = "exec sleep 600"  # a keepaway player that connects to nothing and waits


def _no_leftovers(tmp_path: Path, e: GameError) -> None:
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["prefix"]  # no tmp folder left
    deadline = time.monotonic() + 5
    while any(_alive(p) for p in e.pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in e.pids), "a started process is still running"


@pytest.mark.parametrize("netns", [pytest.param(True, marks=needs_unshare), False])
def test_stall_stops_every_process(tmp_path, fake_rcss, netns):
    prefix = fake_rcss('echo "Hit CTRL-C to exit"; exec sleep 600', PLAYER)  # up, but never logs an episode
    t0 = time.monotonic()
    with pytest.raises(GameError, match=r"game stalled: no new episode within 13 s after episode 0") as ei:
        play_real(prefix, out=tmp_path / "out", episodes=2, stall_s=1, netns=netns)
    assert time.monotonic() - t0 < 30
    assert len(ei.value.pids) == 6  # server, 3 keepers, 2 takers
    _no_leftovers(tmp_path, ei.value)


def test_server_that_exits_at_once(tmp_path, fake_rcss):
    prefix = fake_rcss('echo "bad option" >&2; exit 1', PLAYER)
    t0 = time.monotonic()
    with pytest.raises(GameError, match=r"rcssserver exited at start-up: bad option") as ei:
        play_real(prefix, out=tmp_path / "out", episodes=1, netns=False)
    assert time.monotonic() - t0 < 10
    _no_leftovers(tmp_path, ei.value)


def test_server_that_never_comes_up(tmp_path, fake_rcss):
    prefix = fake_rcss("exec sleep 600", PLAYER)
    with pytest.raises(GameError, match=r"rcssserver not up within 1 s") as ei:
        play_real(prefix, out=tmp_path / "out", episodes=1, startup_s=1, netns=False)
    assert len(ei.value.pids) == 1
    _no_leftovers(tmp_path, ei.value)


FAKE_GAME = r"""
for a in "$@"; do case "$a" in server::keepaway_log_dir=*) d="${a#*=}";; esac; done
echo "Simulator Random Seed: 7"; echo "Hit CTRL-C to exit"
printf '# Keepers: 3\n# Takers:  2\n# Region:  20 x 20\n' > "$d/keepaway.kwy"
echo "Error parsing >(dash 100)(say \"abc<" >&2
i=1; s=0
while true; do sleep 0.2; printf '%d\t%d\t%d\t%d\to\n' $i $s $((s + 10 * i)) $((10 * i)) >> "$d/keepaway.kwy"; s=$((s + 10 * i)); i=$((i + 1)); done
"""


def test_fake_game_success_path(tmp_path, fake_rcss):
    prefix = fake_rcss(FAKE_GAME, PLAYER)
    g = play_real(prefix, out=tmp_path / "out", episodes=3, netns=False, rcg=False)
    assert g.durations().tolist() == [20, 30, 40]  # episode 1 dropped
    assert (g.illegal_commands, g.missed_cycles, g.server_seed, g.rcg) == (1, 0, 7, None)
    assert g.cycles_per_s > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "prefix"]
    info = json.loads((g.out / "game.json").read_text())
    assert info["mean_episode_s"] == pytest.approx(3.0) and info["stopped_at_timeout"] is False
    assert str(tmp_path / "out") in info["commands"]["server"] and ".tmp-" not in info["commands"]["server"]
    assert not (g.out / "pids").exists()


def test_timeout_with_min_episodes_keeps_what_it_has(tmp_path, fake_rcss):
    prefix = fake_rcss(FAKE_GAME, PLAYER)
    g = play_real(prefix, out=tmp_path / "out", episodes=1000, netns=False, rcg=False, timeout_s=6, min_episodes=2)
    assert 2 <= g.episodes < 1000 and len(g.durations()) == g.episodes
    assert json.loads((g.out / "game.json").read_text())["stopped_at_timeout"] is True
    with pytest.raises(GameError, match="game exceeded timeout_s=5 with"):
        play_real(prefix, out=tmp_path / "out2", episodes=1000, netns=False, rcg=False, timeout_s=5)
    assert not (tmp_path / "out2").exists()


@needs_server
@needs_unshare
def test_real_game_few_episodes(tmp_path):
    g = play_real(PREFIX, episodes=3, out=tmp_path / "game", timeout_s=240)
    log = read_kwy(g.kwy)
    assert (log.keepers, log.takers, log.region) == (3, 2, (20.0, 20.0))
    assert len(log.episodes) >= 4 and set(log.episodes["reason"]) <= {"o", "t"}
    assert len(g.durations()) == 3 and (g.durations() > 0).all()
    assert g.illegal_commands == 0
    assert g.rcg is not None and g.rcg.stat().st_size > 0
    assert g.cycles_per_s > 20
    assert sorted(p.name for p in tmp_path.iterdir()) == ["game"]


@needs_unshare
def test_sigterm_during_validate_stops_every_game_and_leaves_no_folder(tmp_path, fake_rcss):
    """Two games at a time that never log an episode; SIGTERM: exit 143, every server and player stopped,
    neither out= nor its temporary folder left."""
    import signal
    import subprocess
    import sys

    prefix = fake_rcss('echo "Hit CTRL-C to exit"; exec sleep 613', "exec sleep 614")
    out = tmp_path / "val"
    p = subprocess.Popen([sys.executable, "-m", "keepaway_bench.cli", "validate", f"rcss={prefix}", "suite=policies",
                          "cells=hand360,hold360", "games=2", "episodes=2", "parallel=2", f"out={out}"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def game_processes() -> list[str]:
        found = subprocess.run(["pgrep", "-f", "sleep 61[34]"], capture_output=True, text=True).stdout.split()
        return [pid for pid in found if pid != str(p.pid)]

    deadline = time.monotonic() + 120
    while len(game_processes()) < 12 and p.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)  # 2 games x (server + 5 players) up
    assert p.poll() is None and len(game_processes()) == 12
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert not out.exists() and not list(tmp_path.glob(".val.tmp-*"))
    assert game_processes() == []
