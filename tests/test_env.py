"""The Gymnasium environment (sim/env.py) and the example of two policies."""

from __future__ import annotations

import importlib.util
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import sim.env  # noqa: E402  (registers the ids)
from sim.env import ENV_IDS, FlightEnv  # noqa: E402
from sim.video.frames import world_view  # noqa: E402
from sim.flight import Mission  # noqa: E402
from sim.video.render import Recorder  # noqa: E402
from worlds import load  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "gym_policies.py"
#: Scenario seeds from a wide range.
SEEDS = [int(s) for s in np.random.default_rng(5150).integers(10_000, 2**31 - 1, 3)]


def obs_equal(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes_without_warnings(env_id):
    env = gym.make(env_id)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)  # includes a new env with render_mode="rgb_array"
        from_gym = [str(w.message) for w in caught if "gymnasium" in w.filename]
        assert from_gym == []
    finally:
        env.close()
        env.close()  # closing twice is allowed


def test_reset_with_the_same_seed_gives_the_same_observation_and_another_seed_another_scenario():
    env = gym.make("pdaco/Battlefield-v0")
    try:
        a, info_a = env.reset(seed=3)
        env.step(env.action_space.sample())
        b, info_b = env.reset(seed=3)
        assert obs_equal(a, b) and info_a["scenario_seed"] == 3
        c, _ = env.reset(seed=SEEDS[0])
        assert not np.array_equal(a["state"], c["state"])  # the start is jittered per scenario
        for key, space in env.observation_space.spaces.items():
            assert a[key].dtype == np.float32 and space.contains(a[key])
    finally:
        env.close()
    other = gym.make("pdaco/Battlefield-v0")
    try:
        assert obs_equal(other.reset(seed=3)[0], a)  # a fresh environment too
    finally:
        other.close()


def test_a_random_episode_ends_truncated_at_the_time_limit():
    env = gym.make("pdaco/Static-v0", max_time=1.5)
    env.action_space.seed(SEEDS[1])
    try:
        env.reset(seed=SEEDS[1])
        steps, terminated, truncated = 0, False, False
        while not (terminated or truncated):
            _, reward, terminated, truncated, info = env.step(env.action_space.sample())
            steps += 1
            assert math.isfinite(reward)
        assert steps == math.ceil(1.5 * 48) and truncated and not terminated
        assert info["outcome"] == "timeout"
    finally:
        env.close()


def test_reward_is_progress_minus_time_and_contact_terminates_with_the_penalty():
    env = FlightEnv("static", progress_weight=2.0, time_penalty=0.5, contact_penalty=50.0)
    try:
        env.reset(seed=SEEDS[2])
        m = env.flight.mission
        box = min(m.spec.boxes, key=lambda b: math.dist(b.center, m.vehicle.read_state()[0][:2]))
        before = m.goal_xy - m.vehicle.read_state()[0][:2]
        _, reward, *_ , info = env.step(np.zeros(2, np.float32))
        after = m.goal_xy - m.vehicle.read_state()[0][:2]
        assert reward == pytest.approx(2.0 * (np.hypot(*before) - np.hypot(*after)) - 0.5 / 48)
        terminated = False
        for _ in range(20 * 48):  # straight into the nearest box
            d = np.asarray(box.center) - m.vehicle.read_state()[0][:2]
            _, reward, terminated, truncated, info = env.step((d / np.hypot(*d)).astype(np.float32))
            if terminated or truncated:
                break
        assert terminated and info["outcome"] == "collision" and reward < -49.0
        assert info["reason"].startswith(f"collision with {box.name} at t = ")
    finally:
        env.close()


def test_rgb_array_render_is_the_frame_a_recorder_writes(tmp_path):
    env = gym.make("pdaco/Static-v0", render_mode="rgb_array", size=(160, 128))
    try:
        env.reset(seed=SEEDS[0])
        env.step(np.array([0.5, 0.5], np.float32))
        frame = env.render()
        assert frame.shape == (128, 160 + 128, 3) and frame.dtype == np.uint8 and frame.std() > 5
    finally:
        env.close()
    # The same world and state through a Recorder and through the frame maker: the same pixels.
    # (A mission's own recording is drawn in a second process: tests/test_video_process.py.)
    with Mission(load("static"), seed=SEEDS[0], frames=True, size=(160, 128)) as m, \
            Recorder(m.client, tmp_path / "f.mp4", size=(160, 128), egl=m.uses_egl) as recorder:
        m.vehicle.read_state()
        m.cycle.replan(0.0, m.vehicle.read_state()[0].copy())
        pos, vel = m.vehicle.read_state()
        panel = m.video.panel(0.0, pos, [], np.zeros((0, 3)))
        written = recorder.frame(pos, vel, panel, **world_view(m.grid_frame)).copy()
        made = m.video.frame_maker.frame(pos, vel, panel, **world_view(m.grid_frame))
        assert np.array_equal(written, made)


def test_without_a_render_mode_render_returns_none():
    env = FlightEnv("static")
    try:
        env.reset(seed=SEEDS[0])
        assert env.render() is None
    finally:
        env.close()


@pytest.mark.parametrize(
    "kw, what",
    [
        ({"world": "atlantis"}, "no shipped world"),
        ({"render_mode": "human"}, "render_mode"),
        ({"window": 0}, "window"),
        ({"window": 2.5}, "window"),
        ({"max_time": -1.0}, "max_time"),
        ({"max_time": float("inf")}, "max_time"),
        ({"dropout": 1.0}, "dropout"),
        ({"time_penalty": -0.1}, "time_penalty"),
        ({"contact_penalty": float("nan")}, "contact_penalty"),
        ({"progress_weight": True}, "progress_weight"),
        ({"size": (100, 100)}, "size"),
        ({"camera": "drone"}, "camera"),
        ({"safety": "yes"}, "safety"),
        ({"planner": "teleport"}, "planner"),
    ],
)
def test_bad_constructor_arguments_are_refused_with_what_to_change(kw, what):
    with pytest.raises(ValueError, match=what):
        FlightEnv(**({"world": "static"} | kw))


@pytest.mark.parametrize("action", [np.array([np.nan, 0.0]), np.zeros(3), "north", [1 + 1j, 0.0],
                                    np.array([0.5 + 0j, 0.0]), ["0.5", "0.5"], [True, False], [[0.1, 0.2]],
                                    [np.inf, 0.0], None, [0.1, None]])
def test_a_bad_action_is_refused(action):
    env = FlightEnv("static")
    try:
        env.reset(seed=SEEDS[0])
        with pytest.raises(ValueError, match="action must be 2 finite real numbers"):
            env.step(action)
        assert env.flight.k == 0  # nothing was flown
    finally:
        env.close()


@pytest.mark.parametrize("seed", [2**70, 2**63, -1, 1.5, True, "3"])
def test_a_seed_outside_the_worlds_range_is_refused(seed):
    env = FlightEnv("static")
    try:
        with pytest.raises(ValueError, match=r"seed must be None or an integer in \[0, 2\*\*63 - 1\]"):
            env.reset(seed=seed)
        env.reset(seed=2**63 - 1)  # the largest seed a world takes
        assert env.flight.mission.seed == 2**63 - 1
    finally:
        env.close()


def _example():
    spec = importlib.util.spec_from_file_location("gym_policies", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_runs_both_policies_and_prints_their_returns(capsys):
    assert _example().main(["--world", "static", "--seed", str(SEEDS[1]), "--max-time", "2"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [ln.split()[0] for ln in lines] == ["random", "planner"]
    for ln in lines:
        assert math.isfinite(float(ln.split()[2])) and "timeout" in ln


@pytest.mark.parametrize("argv, what", [(["--world", "moon"], "--world"), (["--seed", "-4"], "--seed"),
                                        (["--max-time", "0"], "max_time")])
def test_example_bad_input_is_one_line_and_exit_2(argv, what, capsys):
    assert _example().main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and what in err[0]
