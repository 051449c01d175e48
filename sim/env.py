"""The flight as a Gymnasium environment: ``import sim.env`` registers four ids.

``pdaco/Battlefield-v0``, ``pdaco/Convoy-v0``, ``pdaco/Popup-v0`` and
``pdaco/Static-v0`` fly the shipped worlds (``gymnasium.make("pdaco/Static-v0")``
after ``import sim.env``, or ``gymnasium.make("sim.env:pdaco/Static-v0")``,
which imports it). gymnasium 1.x loads no plugins from entry points, so the
import is what registers them. Install with the ``gym`` extra.

One step is one control period (1/48 s) of :class:`sim.flight.loop.Flight`:

- **action**: a horizontal velocity command, ``Box(-1, 1, (2,))`` times the
  vehicle's top speed (m/s, east and north), scaled down to that speed when
  longer; the vehicle flies it at the cruise altitude. By default no
  safety layer acts under the agent (``safety=True`` lets it override the
  command when it predicts contact, as it overrides the follower); the
  sensor and the planner go on as in any flight, so ``info`` carries the
  plan's setpoint (a policy may follow it).
- **observation** (``Dict``, float32): ``occupancy``, the planner's sensed
  grid (obstacles and predicted threat motion, 1 = occupied, outside the
  map 1) in a ``(2 w + 1) x (2 w + 1)`` window of cells centred on the
  vehicle's cell, rows growing north as in the grid; ``state``, position
  (m) and velocity (m/s), ``[x, y, z, vx, vy, vz]``, clipped to the map
  and to twice the top speed; ``goal``, the goal minus the position (m,
  east and north).
- **reward**: ``progress_weight`` times the metres gained towards the goal,
  minus ``time_penalty`` per simulated second, minus ``contact_penalty`` on
  a collision.
- **terminated** on arrival or collision, **truncated** at the time limit (or when the planner
  failed: outcome "error", the vehicle braked to a hover).

``reset(seed=s)`` draws the scenario of seed ``s`` (worlds/scenario.py; the
planner and the sensor take the seed's other streams), so the same seed
gives the same episode; without a seed the scenario seed comes from the
environment's own generator. ``render_mode="rgb_array"`` returns the frame
a recorder of the same size would write (3-D view and map panel).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as err:  # an optional extra
    raise ImportError("sim.env needs gymnasium: pip install 'pdaco-testbed[gym]'") from err

from sim.video.camera import check_camera, check_size
from sim.flight import Flight, Mission
from sim.world.vehicle import CONTROL_HZ
from sim.world.frame import GridFrame
from worlds import load
from worlds.faults import with_faults
from worlds.keys import keys_of
from worlds.schema import MAX_LATENCY_SCALE, MissionSpec
from worlds.spec import MAX_TIME

#: The registered ids and the shipped world each flies.
ENV_IDS = {
    "pdaco/Battlefield-v0": "battlefield",
    "pdaco/Convoy-v0": "convoy",
    "pdaco/Popup-v0": "popup",
    "pdaco/Static-v0": "static",
}
#: Largest window half-width (cells).
MAX_WINDOW = 100
#: Largest scenario seed: a world's ``[mission] seed`` range (worlds/schema.py).
MAX_SEED = int(dict(keys_of(MissionSpec))["seed"].maximum)


def _number(name: str, value: Any, low: float, high: float = math.inf, low_open: bool = False) -> float:
    """``value`` as a float in [low, high] (or (low, high]), else a ValueError saying so."""
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > low if low_open else value >= low) and value <= high
    if not ok:
        span = f"{'(' if low_open else '['}{low:g}, {high:g}]"
        raise ValueError(f"{name} must be a finite number in {span}, got {value!r}")
    return float(value)


def _action(action: Any) -> np.ndarray:
    """``action`` as a (2,) float array: two finite real numbers (ints or floats, not bools, strings or
    complex numbers, which numpy would convert or truncate), else a ValueError saying what it got."""
    try:
        a = np.asarray(action)
    except (TypeError, ValueError):
        a = np.asarray(None)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"action must be 2 finite real numbers in [-1, 1], got {action!r} "
                         f"({'a ' + a.dtype.name if a.dtype.kind != 'O' else 'not numbers'})")
    if a.shape != (2,):
        raise ValueError(f"action must be 2 finite real numbers in [-1, 1] (shape (2,)), got shape {a.shape}: "
                         f"{action!r}")
    a = a.astype(float)
    if not np.isfinite(a).all():
        raise ValueError(f"action must be 2 finite real numbers in [-1, 1], got {action!r}")
    return a


class FlightEnv(gym.Env):
    """One closed-loop flight per episode (see the module docstring).

    Parameters
    ----------
    world : str or Path
        A shipped world's name or a world file (TOML).
    planner : str, optional
        The planner that keeps planning under the agent (its plan is in
        ``info``); default the world's.
    render_mode : None or "rgb_array"
    window : int
        Half-width (cells) of the occupancy window, 1..100.
    max_time : float, optional
        Simulated seconds of an episode; default the world's time limit.
    dropout : float, optional
        Fraction of sensor rays lost per scan, in [0, 1); default the world's.
    progress_weight, time_penalty, contact_penalty : float
        Reward per metre gained, per second flown, and for a collision (all >= 0).
    size : (W, H)
        Pixels of the rendered 3-D view (multiples of 16).
    camera : {"chase", "overview"}
    safety : bool
        Let the reactive safety layer (sim/decide/safety.py) override the agent's
        command when it predicts contact (default False: the agent flies alone).
    latency : {"none", "model", "wall"}, optional
        When the planner's replans take effect (sim/decide/latency.py); default the world's.
    latency_scale : float, optional
        Factor on a replan's cost, in [0, 1e6]; default the world's.
    faults : mapping of str to number, optional
        ``[faults]`` keys to set (``{"wind_speed": 4.0, "gust": 1.0}``, worlds/schema.py's
        FaultSpec), each checked against its key's range; the others stay the world's.
        The observation is the truth; the planner, the follower and the safety layer
        read the noisy state.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(self, world: str | Path = "battlefield", planner: str | None = None, render_mode: str | None = None,
                 window: int = 15, max_time: float | None = None, dropout: float | None = None,
                 progress_weight: float = 1.0, time_penalty: float = 0.1, contact_penalty: float = 100.0,
                 size: tuple[int, int] = (320, 240), camera: str = "chase", safety: bool = False,
                 latency: str | None = None, latency_scale: float | None = None,
                 faults: Mapping[str, float] | None = None):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or not 1 <= window <= MAX_WINDOW:
            raise ValueError(f"window must be a whole number of cells in [1, {MAX_WINDOW}], got {window!r}")
        self.spec_world = load(world)  # WorldError (a ValueError) names what is wrong
        if faults is not None:
            self.spec_world = with_faults(self.spec_world, faults, "FlightEnv(faults=...)")
        self.max_time = None if max_time is None else _number("max_time", max_time, 0.0, MAX_TIME, low_open=True)
        if dropout is not None:
            dropout = _number("dropout", dropout, 0.0, 1.0)
            if dropout >= 1.0:
                raise ValueError(f"dropout must be a fraction in [0, 1), got {dropout!r}")
        self.weights = tuple(_number(n, v, 0.0) for n, v in (
            ("progress_weight", progress_weight), ("time_penalty", time_penalty), ("contact_penalty", contact_penalty)))
        if not isinstance(safety, bool):
            raise ValueError(f"safety must be True or False, got {safety!r}")
        check_size(size)
        check_camera(camera)
        if latency_scale is not None:
            latency_scale = _number("latency_scale", latency_scale, 0.0, MAX_LATENCY_SCALE)
        self.render_mode = render_mode
        self.window = int(window)
        self._options = dict(planner=planner, dropout=dropout, safety=safety, frames=render_mode == "rgb_array",
                             fps=CONTROL_HZ, size=size, camera=camera, latency=latency, latency_scale=latency_scale)
        self._define_spaces()
        self.flight: Flight | None = None
        self._build(self.spec_world.mission.seed)  # builds the world once here, so a bad option fails now

    def _build(self, seed: int) -> None:
        self.flight = Flight(Mission(self.spec_world, seed=seed, **self._options), self.max_time)

    def _define_spaces(self) -> None:
        spec, n = self.spec_world, 2 * self.window + 1
        x0, x1, y0, y1 = GridFrame.from_spec(spec).extent
        z_top = 2.0 * max(spec.altitude[1], spec.vehicle.altitude)
        v = 2.0 * spec.vehicle.max_speed
        self._state_low = np.array([x0, y0, 0.0, -v, -v, -v], dtype=np.float32)
        self._state_high = np.array([x1, y1, z_top, v, v, v], dtype=np.float32)
        self._goal_high = np.array([x1 - x0, y1 - y0], dtype=np.float32)
        self.observation_space = spaces.Dict({
            "occupancy": spaces.Box(0.0, 1.0, (n, n), dtype=np.float32),
            "state": spaces.Box(self._state_low, self._state_high, dtype=np.float32),
            "goal": spaces.Box(-self._goal_high, self._goal_high, dtype=np.float32),
        })
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    # -- the episode ------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """A new flight: the scenario of ``seed`` (or of a seed drawn from the environment's generator)."""
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                                 or not 0 <= seed <= MAX_SEED):
            raise ValueError(f"seed must be None or an integer in [0, 2**63 - 1] (a world's [mission] seed), "
                             f"got {seed!r}")
        super().reset(seed=seed)
        if options is not None and not isinstance(options, dict):
            raise ValueError(f"options must be a dict or None, got {type(options).__name__}")
        scenario = int(seed) if seed is not None else int(self.np_random.integers(0, 2**31 - 1))
        if self.flight is None:  # closed
            self._build(scenario)
        else:
            self.flight.reset(scenario)
        self._distance = self._goal_distance()
        return self._observation(), self._info()

    def step(self, action):
        """One control period flying the velocity ``action`` (normalised, see the module docstring)."""
        if self.flight is None:
            raise RuntimeError("call reset() before step()")
        a = _action(action)
        velocity = np.clip(a, -1.0, 1.0) * self.spec_world.vehicle.max_speed
        norm = math.hypot(velocity[0], velocity[1])
        if norm > self.spec_world.vehicle.max_speed:
            velocity *= self.spec_world.vehicle.max_speed / norm
        flight = self.flight
        flight.step(velocity)
        distance = self._goal_distance()
        progress, per_second, contact = self.weights
        reward = progress * (self._distance - distance) - per_second * flight.dt
        if flight.outcome == "collision":
            reward -= contact
        self._distance = distance
        terminated = flight.outcome in ("arrived", "collision")
        truncated = flight.outcome in ("timeout", "error")  # error: the planner failed, the vehicle hovers
        return self._observation(), float(reward), terminated, truncated, self._info()

    def render(self) -> np.ndarray | None:
        """The frame (H, W + H, 3) uint8 with ``render_mode="rgb_array"``; None without a render mode."""
        if self.render_mode is None:
            return None
        if self.flight is None:
            raise RuntimeError("call reset() before render()")
        f = self.flight
        return f.mission.render_frame(f.t, f.log.replans, f.writer.flown[::4])

    def close(self) -> None:
        """Disconnect the world (may be called again)."""
        if self.flight is not None:
            self.flight.mission.close()
            self.flight = None

    # -- what the agent sees ------------------------------------------------------
    def _goal_distance(self) -> float:
        m = self.flight.mission
        pos = m.vehicle.read_state()[0]
        return math.hypot(m.goal_xy[0] - pos[0], m.goal_xy[1] - pos[1])

    def _observation(self) -> dict[str, np.ndarray]:
        m = self.flight.mission
        pos, vel = m.vehicle.read_state()
        w = self.window
        r, c = (int(x) for x in m.grid_frame.world_to_cell(pos[:2], clip=True))
        padded = np.pad(m.cycle.grid.occupied, w, constant_values=True)  # beyond the map counts as occupied
        occupancy = padded[r : r + 2 * w + 1, c : c + 2 * w + 1].astype(np.float32)
        state = np.clip(np.concatenate([pos, vel]).astype(np.float32), self._state_low, self._state_high)
        goal = np.clip((m.goal_xy - pos[:2]).astype(np.float32), -self._goal_high, self._goal_high)
        return {"occupancy": occupancy, "state": state, "goal": goal}

    def _info(self) -> dict[str, Any]:
        f = self.flight
        sp = f.setpoint
        pos = f.mission.vehicle.read_state()[0]
        return {
            "t": f.t,
            "outcome": f.outcome,
            "reason": f.reason,  # what ended the flight ("collision with b3 at t = 12.40 s"), "" while it flies
            "evading": f.evading,
            "scenario_seed": f.mission.seed,
            "distance_to_goal": self._distance,
            # The plan's setpoint (m, m/s): where the follower would fly now; the vehicle while holding.
            "setpoint": pos.copy() if sp is None else sp.position.copy(),
            "setpoint_velocity": np.zeros(3) if sp is None else sp.velocity.copy(),
        }


def _register() -> None:
    for env_id, world in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="sim.env:FlightEnv", kwargs={"world": world})


_register()
