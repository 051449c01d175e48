"""The closed-form gain design (controllers/gains.py) against python-control's
pole placement (controllers/tuning.place_gains), and what a flight imports."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from controllers.gains import Gains, design_gains
from controllers.tuning import place_gains
from sim.world.vehicle import CONTROL_HZ
from worlds.tuning import ControlTuning

ROOT = Path(__file__).resolve().parents[1]


def _close(a: Gains, b: Gains) -> bool:
    ga = np.array([a.kp, a.ki, a.kd, a.tf, a.dt])
    gb = np.array([b.kp, b.ki, b.kd, b.tf, b.dt])
    # 1e-12 relative to each gain, absolute below 1 (seen: 2.5e-15 over 3000 draws).
    return bool(np.all(np.abs(ga - gb) <= 1e-12 * np.maximum(np.abs(ga), 1.0)))


def _args(bandwidth, damping, mass, drag_per_mass, control_hz, integral_ratio, filter_ratio):
    """Design arguments; drag is drawn per mass and kept below what the damping allows."""
    c = min(drag_per_mass, (2.0 * damping + integral_ratio) * bandwidth * (1.0 - 1e-9))
    return dict(bandwidth=bandwidth, damping=damping, mass=mass, drag=c * mass, control_hz=control_hz,
                integral_ratio=integral_ratio, filter_ratio=filter_ratio)


# A seeded grid over the design space: bandwidths 0.1-20 rad/s, damping 0.3-3
# (under-, critically and over-damped), masses 0.05-50 kg, drag 0 to the most
# the damping allows, 24-1000 Hz, PD and PID, filter ratios 2-50.
_RNG = np.random.default_rng(20240614)
_GRID = [
    _args(
        bandwidth=float(w), damping=float(z), mass=float(m), drag_per_mass=float(c),
        control_hz=float(hz), integral_ratio=float(a), filter_ratio=float(f),
    )
    for w in (0.1, 0.5, 2.0, 7.0, 20.0)
    for z in (0.3, 0.8, 1.0, 3.0)
    for a in (0.0, 0.05, 1.0)
    for m, c, hz, f in [tuple(_RNG.uniform(lo, hi) for lo, hi in ((0.05, 50.0), (0.0, 5.0), (130.0, 1000.0), (2.0, 50.0)))]
]


@pytest.mark.parametrize("kwargs", _GRID, ids=lambda k: "w{bandwidth:g}-z{damping:g}-a{integral_ratio:g}".format(**k))
def test_closed_form_equals_python_control_on_a_grid(kwargs):
    assert _close(design_gains(**kwargs), place_gains(**kwargs)), (design_gains(**kwargs), place_gains(**kwargs))


@settings(max_examples=200, deadline=None)
@given(
    bandwidth=st.floats(0.05, 15.0),
    damping=st.floats(0.2, 4.0),
    mass=st.floats(0.01, 100.0),
    drag_per_mass=st.floats(0.0, 10.0),
    control_hz=st.floats(48.0, 2000.0),
    integral_ratio=st.one_of(st.just(0.0), st.floats(0.001, 2.0)),
    filter_ratio=st.floats(1.0, 100.0),
)
def test_closed_form_equals_python_control(bandwidth, damping, mass, drag_per_mass, control_hz, integral_ratio, filter_ratio):
    kw = _args(bandwidth, damping, mass, drag_per_mass, control_hz, integral_ratio, filter_ratio)
    assert _close(design_gains(**kw), place_gains(**kw))


def test_flight_defaults_are_the_documented_formulas():
    # The flight's own design (worlds/tuning.py's ControlTuning, at the 48 Hz control rate) on a
    # vehicle of 1 kg with drag 0.3 kg/s: kp = w^2, kd = 2 zeta w - b/m, no integral, tf = 1 / (10 w).
    c = ControlTuning()
    w, z = c.bandwidth, c.damping
    g = design_gains(w, z, 1.0, 0.3, CONTROL_HZ)
    assert (g.kp, g.ki, g.kd, g.tf, g.dt) == pytest.approx((w * w, 0.0, 2.0 * z * w - 0.3, 1.0 / (10.0 * w),
                                                            1.0 / CONTROL_HZ))
    assert (w, z) == (2.0, 0.8)  # what the shipped flights fly (flight versions 1 and 2)


@pytest.mark.parametrize("kwargs, match", [
    ({"mass": 0.0}, "mass"), ({"drag": math.nan}, "drag"), ({"bandwidth": 40.0}, "Nyquist"),
    ({"filter_ratio": 0.0}, "filter_ratio"), ({"drag": 50.0}, "drag per mass"),
])
def test_both_designs_refuse_the_same_inputs(kwargs, match):
    for design in (design_gains, place_gains):
        with pytest.raises(ValueError, match=match):
            design(**kwargs)


def _modules_after(code: str) -> set[str]:
    out = subprocess.run(
        [sys.executable, "-c", f"{code}\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"],
        cwd=ROOT, capture_output=True, text=True, check=True, env={"PYTHONPATH": str(ROOT), "PATH": ""},
    )
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_a_flight_imports_no_python_control_nor_matplotlib():
    mods = _modules_after("import sim.run, sim.flight, controllers")
    assert not any(m == "control" or m.startswith(("control.", "matplotlib", "scipy.signal")) for m in mods), \
        sorted(m for m in mods if m.startswith(("control", "matplotlib", "scipy.signal")))


def test_controllers_loads_the_analysis_on_first_use():
    mods = _modules_after("import controllers\nassert 'control' not in __import__('sys').modules\n"
                          "from controllers import analyse, LoopReport\nassert analyse.__module__ == 'controllers.tuning'")
    assert "control" in mods
    import controllers
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        controllers.nope  # noqa: B018
