"""Closed-loop flights: arrival within the time limit, never touching anything.

Clearance comes from the flight log, computed by PyBullet's closest-point
queries between the vehicle's sphere and every box and active threat volume.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sim import run
from sim.flight import Mission
from conftest import assert_safe_arrival
from worlds import available, load

DATA = Path(__file__).parent / "data" / "worlds"


def fly(world: str, planner: str | None = None, seed: int | None = None, **kw):
    with Mission(load(world), planner=planner, seed=seed, **kw) as m:
        return m.run()


def test_battlefield_flight_with_pdaco_arrives_without_collision():
    result, log = fly("battlefield")
    assert_safe_arrival(result, log)
    assert not log.ambushes  # the battlefield's radars never switch on around the vehicle
    assert result.planner == "pdaco" and result.replans > 10
    # It really replanned around what popped up and moved.
    assert {r.reason for r in log.replans} >= {"period", "blocked"}


def test_battlefield_with_dropped_rays_is_still_collision_free():
    result, log = fly("battlefield", dropout=0.1)
    assert_safe_arrival(result, log)


def test_same_seed_same_flight():
    a, la = fly("static", seed=4)
    b, lb = fly("static", seed=4)
    assert np.array_equal(la.position, lb.position)
    assert a.replans == b.replans


def test_walled_off_goal_fails_with_a_reason(tmp_path, capsys):
    log = tmp_path / "walled.json"
    code = run.main(["--world", str(DATA / "walled.toml"), "--no-video", "--quiet", "--log", str(log)])
    assert code == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "no path to the goal" in out
    data = json.loads(log.read_text())
    assert data["result"]["arrived"] is False
    assert data["replans"] and all(r["reason"] == "no path" for r in data["replans"])


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--world", "atlantis"], "no shipped world"),
        (["--planner", "teleport"], "unknown planner"),
        (["--max-time", "-3"], "max-time"),
        (["--size", "big"], "--size"),
    ],
)
def test_bad_input_exits_2_with_one_line(argv, message, capsys):
    assert run.main(argv + ["--no-video", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_log_has_what_the_issue_asks(tmp_path):
    log = tmp_path / "static.json"
    assert run.main(["--world", "static", "--no-video", "--quiet", "--log", str(log)]) == 0
    data = json.loads(log.read_text())
    k = len(data["t"])
    assert k > 100
    for key in ("position", "velocity", "setpoint"):
        assert np.asarray(data[key]).shape == (k, 3)
    assert np.asarray(data["clearance"]).shape == (k, len(data["obstacles"]))
    r = data["replans"][0]
    assert {"t", "reason", "iterations", "seconds", "length"} <= set(r)
    assert data["result"]["arrived"] is True


def test_an_ambush_is_logged_and_only_excused_until_the_vehicle_is_clear():
    result, log = fly(str(DATA / "trap.toml"))  # "trapper" switches on around the vehicle at 3.3 s
    assert result.ambushes == len(log.ambushes) == 1
    t, name, clearance = log.ambushes[0]
    assert name == "trapper" and 3.3 <= t <= 3.35 and clearance < 3.0
    j = log.names.index(name)
    assert float(log.clearance[:, j].min()) <= 0.0  # really inside it: that is what is excused
    assert "ambushed by 1 radar" in result.summary()
    # A threat volume is not a solid: switching on around the vehicle must not fling it.
    assert float(np.linalg.norm(log.velocity, axis=1).max()) < 8.0
    assert_safe_arrival(result, log)


#: 20 scenario seeds per world from a wide range (the arena's 1000-1099 stay unused).
WIDE_SEEDS = [int(s) for s in np.random.default_rng(424242).integers(2000, 2**31 - 1, 20)]


@pytest.mark.slow
@pytest.mark.parametrize("world", available())
@pytest.mark.parametrize("planner", ["pdaco", "astar"])
@pytest.mark.parametrize("seed", WIDE_SEEDS)
def test_every_world_every_seed(world, planner, seed):
    result, log = fly(world, planner=planner, seed=seed, dropout=0.1)
    assert_safe_arrival(result, log)
    # The plan itself turns back at most twice (plan commitment). An evasive
    # retreat and its return are route reversals too, and some flights need
    # them: battlefield A* 139307899 turns back 3 times, all while waiting for
    # street_sweeper (1.6 m/s) to pass (a822685; once at e596c19).
    assert result.plan_reversals <= 2, (result.reversals, result.plan_reversals)


def test_flight_video_opens_with_expected_frames_and_is_not_blank(tmp_path):
    import imageio.v3 as iio

    video = tmp_path / "static.mp4"
    code = run.main(["--world", "static", "--max-time", "2.5", "--record", str(video), "--quiet"])
    assert code == 1  # 2.5 s is too short to arrive: a failed mission, but a complete video
    frames = np.stack(list(iio.imiter(video)))
    fps = 24
    assert abs(len(frames) - 2.5 * fps) <= 1
    assert frames.shape[1:] == (480, 640 + 480, 3)
    view, panel = frames[-1][:, :640], frames[-1][:, 640:]
    assert view.std() > 10 and panel.std() > 10
    # The replanning is visible: the map panel changes over the flight.
    assert np.abs(frames[-1][:, 640:].astype(int) - frames[0][:, 640:].astype(int)).mean() > 0.5
    assert (tmp_path / "static.json").exists()


def test_radar_popping_up_mid_period_triggers_a_replan_at_once():
    result, log = fly(str(DATA / "ambush.toml"))
    assert_safe_arrival(result, log)
    appear = 3.3
    first_after = min((r for r in log.replans if r.t >= appear), key=lambda r: r.t)
    assert first_after.reason == "watch"
    assert first_after.t - appear <= 0.125 + 1 / 48 + 1e-9  # the next short look, not the next period
    assert np.isfinite(first_after.length)
