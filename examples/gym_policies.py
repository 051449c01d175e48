"""Two policies through the Gymnasium environment, nothing trained.

``python examples/gym_policies.py --world static --seed 3`` flies one
episode with a random policy (uniform velocity commands) and one with a
policy that follows the planner's plan (the follower's setpoint in
``info``, which PDACO keeps replanning under the agent), both on the same
scenario, and prints one line per policy: return, outcome, steps and
simulated seconds. Needs the ``gym`` extra (gymnasium).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np

#: Gain (1/s) pulling the planner-following command back onto the setpoint.
FOLLOW_GAIN = 1.5


def random_policy(rng: np.random.Generator) -> Callable[[dict, dict], np.ndarray]:
    """Uniform commands in the action box, drawn from ``rng``."""
    return lambda obs, info: rng.uniform(-1.0, 1.0, 2).astype(np.float32)


def planner_policy(max_speed: float) -> Callable[[dict, dict], np.ndarray]:
    """Fly the plan: the setpoint's velocity plus a pull towards the setpoint, normalised by ``max_speed`` (m/s)."""

    def act(obs: dict, info: dict) -> np.ndarray:
        position = obs["state"][:3]
        v = info["setpoint_velocity"][:2] + FOLLOW_GAIN * (info["setpoint"][:2] - position[:2])
        return np.clip(v / max_speed, -1.0, 1.0).astype(np.float32)

    return act


def episode(env, policy: Callable[[dict, dict], np.ndarray], seed: int) -> tuple[float, str, int, float]:
    """One episode on scenario ``seed``: (return, outcome, steps, simulated seconds)."""
    obs, info = env.reset(seed=seed)
    total, steps, done = 0.0, 0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += reward
        steps += 1
        done = terminated or truncated
    return total, info["outcome"], steps, info["t"]


def _parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description="A random and a planner-following policy through the flight environment.")
    ap.add_argument("--world", default="static", help="battlefield, convoy, popup or static (default static)")
    ap.add_argument("--seed", type=int, default=3, help="scenario seed, a non-negative integer (default 3)")
    ap.add_argument("--max-time", type=float, default=None, help="episode limit, simulated seconds (default the world's)")
    ap.add_argument("--safety", action="store_true", help="let the safety layer override both policies near threats")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    a = _parse(argv)
    try:
        import gymnasium as gym

        import sim.env  # registers the ids

        ids = {world: env_id for env_id, world in sim.env.ENV_IDS.items()}
        if a.world not in ids:
            raise ValueError(f"--world must be one of {', '.join(sorted(ids))}, got {a.world!r}")
        if a.seed < 0:
            raise ValueError(f"--seed must be a non-negative integer, got {a.seed}")
        env = gym.make(ids[a.world], max_time=a.max_time, safety=a.safety)
    except (ImportError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        max_speed = env.unwrapped.spec_world.vehicle.max_speed
        policies = {"random": random_policy(np.random.default_rng(a.seed)), "planner": planner_policy(max_speed)}
        for name, policy in policies.items():
            ret, outcome, steps, t = episode(env, policy, a.seed)
            print(f"{name:8s} return {ret:9.2f}  {outcome:9s} after {steps} steps ({t:.1f} s) on {a.world}, "
                  f"scenario seed {a.seed}{', safety layer on' if a.safety else ''}")
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
