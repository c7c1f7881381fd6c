"""Physics probes of issue 15 (validation/probes.py): the statistics and table code on small fixed data, the
sim side deterministically, the error paths with fake servers, and (with KEEPAWAY_RCSS_PREFIX naming a built
prefix) a short run on the real rcssserver."""
from __future__ import annotations

import json
import math
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from keepaway_bench.validation import probes as P
from keepaway_bench.validation.server import _alive

PREFIX = os.environ.get("KEEPAWAY_RCSS_PREFIX")
needs_server = pytest.mark.skipif(not PREFIX, reason="KEEPAWAY_RCSS_PREFIX not set (the real server is not built in CI)")
needs_unshare = pytest.mark.skipif(shutil.which("unshare") is None or os.geteuid() != 0,
                                   reason="unshare -n needs root")


# ------------------------------------------------------------------------------------------------
# statistics
# ------------------------------------------------------------------------------------------------
def test_compare_noise_free_equal_and_different():
    a = np.full(10, 1.5)
    r = P.compare(a, a.copy())
    assert r["inside_noise"] and r["diff"] == 0.0 and r["sd_ok"] is None and r["tol"] == pytest.approx(1.5e-5)
    assert math.isnan(r["ks_p"])
    r = P.compare(a, a + 1e-3)  # far above the 6-digit quantum, no noise to hide it
    assert not r["inside_noise"] and math.isnan(r["z"])
    r = P.compare(a, a + 1e-6)  # below the quantum
    assert r["inside_noise"]


def test_compare_mean_shift_and_sd_change():
    g = np.random.default_rng(3)
    real = g.normal(0.0, 1.0, 1000)
    same = g.normal(0.0, 1.0, 1000)
    r = P.compare(real, same)
    assert r["inside_noise"] and r["sd_ok"] is True and abs(r["z"]) < 2
    assert r["tol"] == pytest.approx(2 * math.sqrt(real.var(ddof=1) / 1000 + same.var(ddof=1) / 1000))
    shifted = P.compare(real, same + 0.5)
    assert not shifted["inside_noise"] and shifted["sd_ok"] is True
    assert shifted["diff"] == pytest.approx(same.mean() + 0.5 - real.mean())
    assert shifted["z"] == pytest.approx(shifted["diff"] / (shifted["tol"] / 2))
    assert shifted["z"] > 10
    wide = P.compare(real, same * 2.0 - same.mean() * 2.0 + real.mean())  # same mean, twice the sd
    assert wide["diff"] == pytest.approx(0.0, abs=1e-12)
    assert wide["sd_ok"] is False and not wide["inside_noise"]


def test_compare_degrees_quantum():
    # noise-free whole degrees: a 1-degree rounding allowance; noisy ones get none
    assert P.compare(np.full(5, 30.0), np.full(5, 31.0), "deg")["inside_noise"]
    assert not P.compare(np.full(5, 30.0), np.full(5, 32.0), "deg")["inside_noise"]
    g = np.random.default_rng(0)
    real = np.rint(g.uniform(27, 33, 1000))
    r = P.compare(real, real + 0.5, "deg")
    assert r["tol"] < 0.5 and not r["inside_noise"]


def test_compare_bad_arguments():
    with pytest.raises(ValueError, match="at least 2"):
        P.compare(np.array([1.0]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="1-D"):
        P.compare(np.zeros((3, 2)), np.zeros(3))
    with pytest.raises(ValueError, match="non-finite"):
        P.compare(np.array([1.0, np.nan]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError, match="kind"):
        P.compare(np.zeros(3), np.zeros(3), "radians")


def test_se_of_sd_and_ks():
    g = np.random.default_rng(1)
    u = g.uniform(0, 1, 20000)
    # U(0, 1): sd^2 = 1/12, m4 = 1/80 -> se = sqrt((1/80 - 1/144) / (4/12 n))
    assert P.se_of_sd(u) == pytest.approx(math.sqrt((1 / 80 - 1 / 144) / (4 / 12 * len(u))), rel=0.05)
    assert P.se_of_sd(np.ones(5)) == 0.0
    assert math.isnan(P.se_of_sd(np.ones(1)))
    d, p = P.ks_2samp(u[:500], u[:500])
    assert d == 0.0 and p == 1.0
    d, p = P.ks_2samp(np.arange(100.0), np.arange(100.0) + 1000)
    assert d == 1.0 and p < 1e-10
    d, p = P.ks_2samp(u[:1000], u[1000:2000])
    assert d < 0.08 and p > 0.01


def _synthetic_roll(v0: float, decay: float, reps: int = 4, cycles: int = 20) -> np.ndarray:
    """Noise-free ball roll-out along +x: obs[r, k - 1] is the state after k steps."""
    obs = np.zeros((reps, cycles, 2, 5))
    obs[:, :, 1, :] = (-41.0, -30.0, 0.0, 0.0, 0.0)
    obs[:, :, 0, 4] = np.nan
    x = -20.0
    v = v0
    for k in range(cycles):
        x += v
        v *= decay
        obs[:, k, 0, :4] = (x, 0.0, v, 0.0)
    return obs


def test_known_decay_recovered_and_table():
    roll = next(s for s in P.scenarios(["ball"]) if s.name == "roll_v2")
    quantities = {q.name: q for q in roll.quantities}
    obs = _synthetic_roll(2.0, 0.94)
    assert quantities["decay per cycle, cycles 1..20"].fn(obs) == pytest.approx(np.full(4, 0.94), abs=1e-12)
    assert quantities["speed after 5 cycles"].fn(obs) == pytest.approx(np.full(4, 2.0 * 0.94 ** 5))
    assert quantities["x after 20 cycles"].fn(obs) == pytest.approx(np.full(4, -20 + 2.0 * (1 - 0.94 ** 20) / 0.06))
    rows = P.table([roll], {"roll_v2": obs}, {"roll_v2": _synthetic_roll(2.0, 0.95)})
    assert [r["quantity"] for r in rows] == [q.name for q in roll.quantities]
    by = {r["quantity"]: r for r in rows}
    assert by["decay per cycle, cycles 1..20"]["diff"] == pytest.approx(0.01, abs=1e-12)
    assert not by["decay per cycle, cycles 1..20"]["inside_noise"]
    assert by["speed after 1 cycles"]["diff"] == pytest.approx(2.0 * 0.01)
    assert by["direction after 5 cycles (rel. to start)"]["inside_noise"]  # both 0
    same = P.table([roll], {"roll_v2": obs}, {"roll_v2": obs.copy()})
    assert all(r["inside_noise"] for r in same)
    ctrl = P.control_table([roll], {"roll_v2": obs})
    assert all(r["inside_noise"] and r["n_real"] == 2 for r in ctrl)


def test_nominal_kick_velocity_is_the_spec_formula():
    # §5.3: eff = power * 0.027 * (1 - 0.25 dir_diff / 180 - 0.25 dist_ball / 0.7)
    vx, vy = P.nominal_kick_velocity((0.0, 0.0, 0.0), (0.6, 0.0, 0.0, 0.0), 100.0, 0.0)
    assert (vx, vy) == pytest.approx((2.7 * (1 - 0.25 * 0.215 / 0.7), 0.0))
    vx, vy = P.nominal_kick_velocity((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0, 0.0), 100.0, 180.0)
    assert (vx, vy) == pytest.approx((-2.7 * (1 - 0.25 - 0.25 * 0.615 / 0.7), 0.0), abs=1e-12)
    assert P.nominal_kick_velocity((0.0, 0.0, 0.0), (1.1, 0.0, 0.0, 0.0), 100.0, 0.0) == (0.0, 0.0)
    vx, vy = P.nominal_kick_velocity((0.0, 0.0, 0.0), (0.5, 0.0, 2.0, 0.0), 100.0, 0.0)
    assert math.hypot(vx, vy) == pytest.approx(3.0)  # ball_speed_max of rcssserver 19


def test_parse_see_global_and_quantise():
    msg = ('(see_global 12 ((g l) -52.5 0) ((g r) 52.5 0) ((b) 1.23457 -0.5 2.5e-05 -1e-06) '
           '((p "probe" 1) 0.1 0.2 0.3 -0.4 -91 0 k) ((p "probe" 2 goalie) -37 -30 0 0 0 0) ((p "other" 1) 5 5 0 0 0 0))')
    t, st = P.parse_see_global(msg, (("probe", 1), ("probe", 2)))
    assert t == 12
    assert st[0, :4] == pytest.approx([1.23457, -0.5, 2.5e-05, -1e-06]) and math.isnan(st[0, 4])
    assert st[1] == pytest.approx([0.1, 0.2, 0.3, -0.4, -91])
    assert st[2] == pytest.approx([-37, -30, 0, 0, 0])
    with pytest.raises(P.ProbeError, match="unreadable see_global"):
        P.parse_see_global("(see_global 3)", (("probe", 1),))
    q = P.quantise(np.array([[1.234567891, 0.000123456789, -12.3456789, 3.0, 59.5]]))
    assert q[0, :4] == pytest.approx([1.23457, 0.000123457, -12.3457, 3.0], rel=0, abs=1e-12)
    assert q[0, 4] == 60.0  # rint: half to even
    assert P.quantise(np.array([[0, 0, 0, 0, -90.6]]))[0, 4] == -91.0


def test_scenarios_and_probe_names():
    names = [s.name for s in P.scenarios(None)]
    assert len(names) == len(set(names))
    assert {s.probe for s in P.scenarios(["kick", "turn"])} == {"kick", "turn"}
    assert {s.mode for s in P.scenarios(None)} == {"physics", "keepaway"}
    assert all(len(s.players) <= len(P.ROSTERS[s.mode]) for s in P.scenarios(None))
    for bad in (["kick", "spin"], []):
        with pytest.raises(ValueError, match="probes="):
            P.scenarios(bad)
    for s in P.scenarios(None):
        assert s.cycles >= 1 and all(len(row) == len(s.players) for row in s.commands)
        assert "src/" in s.source and "§" in s.source


# ------------------------------------------------------------------------------------------------
# sim side
# ------------------------------------------------------------------------------------------------
def test_run_sim_deterministic():
    scs = P.scenarios(["collide", "kick"])
    a = P.run_sim(scs, 6, seed=4)
    b = P.run_sim(scs, 6, seed=4)
    c = P.run_sim(scs, 6, seed=5)
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True)
    assert not np.array_equal(a["p100_ahead0.6"], c["p100_ahead0.6"], equal_nan=True)
    # a scenario's numbers do not depend on the other probes run beside it
    alone = P.run_sim(P.scenarios(["kick"]), 6, seed=4)
    assert np.array_equal(alone["p100_ahead0.6"], a["p100_ahead0.6"], equal_nan=True)
    # noise-free outcomes: a placed overlap separated to 0.6 about the midpoint, a kick out of reach
    assert a["placed_overlap"][:, 0, 1, 0] == pytest.approx(np.full(6, -0.15))
    assert a["placed_overlap"][:, 0, 2, 0] == pytest.approx(np.full(6, 0.45))
    assert np.all(a["p100_outside1.10"][:, 0, 0, 2:4] == 0.0)
    # the kick is noisy: six different results, all near the noise-free 2.49 m/cycle (times decay 0.94)
    v = np.hypot(a["p100_ahead0.6"][:, 0, 0, 2], a["p100_ahead0.6"][:, 0, 0, 3])
    assert len(set(v.tolist())) == 6 and np.all(np.abs(v - 2.7 * (1 - 0.25 * 0.215 / 0.7) * 0.94) < 0.3)
    with pytest.raises(ValueError, match="reps"):
        P.run_sim(scs, 1)


def test_run_sim_referee_rules():
    scs = P.scenarios(["referee"])
    sim = P.run_sim(scs, 3, seed=1)
    expect = {"out_ball_at_rest_x9.99": 2, "out_ball_at_rest_x10.0": 1, "out_ball_at_rest_y-10.0": 1,
              "out_ball_rolling_out": 1, "taker_near_0.5": 5, "taker_and_keeper_near": 5, "taker_at_1.08": 5,
              "taker_at_1.09": 9, "keeper_only_near": 9, "taker_gap_nobody": 6, "taker_gap_keeper": 8}
    for name, cycles in expect.items():
        assert np.all(P._end_cycle(sim[name]) == cycles), name
    o = sim["reset_layout"]
    assert np.all(o[:, 0, 0, :4] == [-6.0, -6.0, 0.0, 0.0])
    slots = np.stack([P._slot(o, k) for k in (1, 2, 3)], axis=1)
    assert np.all((slots[:, 1] - slots[:, 0]) % 3 == 1) and np.all((slots[:, 2] - slots[:, 0]) % 3 == 2)
    assert np.all(np.abs(o[:, 0, 4:, 0] + 10) <= 3) and np.all(np.abs(o[:, 0, 4:, 1] - 10) <= 3)  # takers' corner


# ------------------------------------------------------------------------------------------------
# bad input and fake servers
# ------------------------------------------------------------------------------------------------
def test_main_bad_arguments(capsys, tmp_path):
    for argv, msg in ((["prefix=/x", "out=/y", "colour=red"], "probes: 'colour=red' is not allowed; allowed: prefix=, out=, "),
                      (["prefix=/x", "out=/y", "reps=many"], "probes: reps: 'many' is not allowed; allowed: integers"),
                      (["prefix=/x", "out=/y", "probes=kick,spin"], "probes="),
                      (["out=/y"], "missing prefix=DIR"),
                      (["prefix=/x", "out=/y", "reps=1"], "reps=1"),
                      (["prefix=/x", "out=/y", "timeout_s=-1"], "probes: timeout_s: '-1' is not allowed; allowed: a finite number > 0"),
                      (["prefix"], "probes: 'prefix' is not allowed")):
        assert P.main(argv) == 1
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: ") and msg in err and "\n" not in err
    out = tmp_path / "o"
    assert P.main([f"prefix={tmp_path / 'none'}", f"out={out}", "reps=4"]) == 1
    assert "missing binary" in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def _fake_prefix(tmp_path: Path, fake_rcss, body: str) -> tuple[Path, Path]:
    """A fake rcssserver that writes its pid to tmp_path/fake.pid, then runs ``body``."""
    pidfile = tmp_path / "fake.pid"
    return fake_rcss(f"echo $$ > {pidfile}\n{body}"), pidfile


@pytest.mark.parametrize("body, msg", [
    ("sleep 60", "rcssserver not up within 1 s"),
    ("echo 'Hit CTRL-C to exit'; sleep 60", "trainer: no (init ok) from rcssserver within 2 s"),
    ("echo bad option >&2; exit 3", "rcssserver exited at start-up (3): bad option"),
])
def test_fake_servers_fail_in_bounded_time(tmp_path, fake_rcss, body, msg):
    prefix, pidfile = _fake_prefix(tmp_path, fake_rcss, body)
    out = tmp_path / "out"
    t0 = time.monotonic()
    with pytest.raises(P.ProbeError) as e:
        P.run_probes(prefix, out, reps=4, probes=["turn"], startup_s=1, msg_timeout_s=2, netns=False, port=47310)
    assert msg in str(e.value) and "\n" not in str(e.value)
    assert time.monotonic() - t0 < 30
    assert not out.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["fake.pid", "prefix"]
    pid = int(pidfile.read_text())
    deadline = time.monotonic() + 5
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive(pid)


def test_run_probes_timeout_stops_everything(tmp_path, fake_rcss):
    prefix, pidfile = _fake_prefix(tmp_path, fake_rcss, "sleep 60")
    t0 = time.monotonic()
    with pytest.raises(P.ProbeError, match="exceeded timeout_s=8"):
        P.run_probes(prefix, tmp_path / "out", reps=4, probes=["turn"], startup_s=60, timeout_s=8, netns=False,
                     port=47320)
    assert time.monotonic() - t0 < 30
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fake.pid", "prefix"]  # the server had started
    assert not _alive(int(pidfile.read_text()))


# ------------------------------------------------------------------------------------------------
# the real server
# ------------------------------------------------------------------------------------------------
@needs_server
@needs_unshare
def test_real_probes_short(tmp_path):
    out = tmp_path / "physics"
    rows = P.run_probes(PREFIX, out, reps=20, probes=["kick", "collide", "referee"], timeout_s=300)
    assert sorted(p.name for p in out.iterdir()) == ["physics.csv", "physics.json", "physics.md", "real_probes.npz"]
    meta = json.loads((out / "physics.json").read_text())
    assert meta["reps"] == 20 and meta["real"]["player_type_0"]["kick_rand"] == "0.1"
    assert meta["real"]["server_param"]["ball_speed_max"] == "3"
    with np.load(out / "real_probes.npz") as z:
        assert z["p100_ahead0.6"].shape == (20, 1, 3, 5) and z["reset_layout"].shape == (20, 1, 6, 5)
        stored = {k: P.quantise(z[k].astype(float)) for k in z.files}
    again = P.table(P.scenarios(["kick", "collide", "referee"]), stored, P.run_sim(P.scenarios(["kick", "collide",
                                                                                            "referee"]), 20))
    assert [r["real_mean"] for r in again] == [r["real_mean"] for r in rows]  # the table comes from the stored file
    assert [r["sim_mean"] for r in again] == [r["sim_mean"] for r in rows]
    by = {(r["scenario"], r["quantity"]): r for r in rows}
    # noise-free on both sides: exactly the same numbers
    for key in (("p100_outside1.10", "ball speed after 1 cycle"), ("placed_overlap", "player 1 x"),
                ("placed_overlap", "distance"), ("ball_into_player", "ball-player distance")):
        r = by[key]
        assert r["real_sd"] < 1e-5 and r["inside_noise"], key  # 6-digit printing only
    assert by[("placed_overlap", "player 2 x")]["real_mean"] == pytest.approx(0.45)
    for name, cycles in (("out_ball_at_rest_x9.99", 2), ("out_ball_at_rest_x10.0", 1), ("taker_at_1.09", 9),
                         ("taker_gap_keeper", 8)):
        r = by[(name, "cycles until the episode ends")]
        assert r["real_mean"] == cycles and r["real_sd"] == 0.0 and r["inside_noise"], name
    assert meta["real"]["modes"]["keepaway"]["cycles"] > 0
    kick = by[("p100_ahead0.6", "ball speed after 1 cycle")]
    assert kick["real_sd"] > 0.01 and abs(kick["real_mean"] - 2.49268 * 0.94) < 0.05
    assert "| probe | scenario |" in (out / "physics.md").read_text()
