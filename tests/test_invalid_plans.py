"""Paths that are no way to fly are logged and not flown (issue 27): benchmarks/faulty_planners.py's
planners answering well-formed paths through buildings, jumping, off the vehicle's cell, short of the
goal, flown in the static world with the safety layer off (nothing below the plan to save the vehicle)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from sim.decide.policy import Decision, Reason
from sim.flight import Mission
from worlds import load

FAULTY = "benchmarks.faulty_planners:"
#: Simulated seconds of each flight: 20 sensing periods, long enough for the straight line to hit a box.
MAX_TIME = 10.0


def _fly(cls: str, max_time: float = MAX_TIME):
    with Mission(load("static"), planner=FAULTY + cls, seed=1, safety=False) as m:
        return m.run(max_time=max_time)


def test_the_straight_line_would_collide_in_the_static_world():
    # What the check keeps the vehicle from: the straight line start-goal flown as a route hits a box.
    spec = load("static")
    with Mission(spec, seed=1, safety=False, route=[spec.start, spec.goal]) as m:
        result, _ = m.run(max_time=MAX_TIME)
    assert result.outcome == "collision"


@pytest.mark.parametrize("cls, why", [
    ("StraightLine", r"cell \d+ \(\d+, \d+\) is occupied|step \d+ cuts the corner"),
    ("EveryFourthCell", r"step 1 jumps from \(\d+, \d+\) to \(\d+, \d+\)"),
    ("OffStart", r"it starts at \(\d+, \d+\), not at the vehicle's cell"),
    ("Halfway", r"it ends at \(\d+, \d+\), not at the goal cell \(19, 19\)"),
    ("GoalOnly", r"it starts at \(19, 19\), not at the vehicle's cell"),
])
def test_an_invalid_path_is_logged_and_never_flown(cls, why):
    result, log = _fly(cls)
    assert result.outcome == "timeout" and result.min_clearance > 0.0  # no collision, safety layer off
    assert len(log.replans) >= 20 and result.invalid == len(log.replans)
    for r in log.replans:
        assert r.decision == Decision.INVALID and re.fullmatch(why + ".*", r.why), r
        # Nothing flown to the goal: a refuge nearby, or a hover (the no-path rule).
        assert r.reason == Reason.NO_PATH
    assert "invalid path(s) not flown" in result.summary()
    # The vehicle stayed near its start (a refuge is within the policy's refuge radius).
    reach = load("static").policy.refuge_radius + 1.0
    assert np.hypot(*(log.position[:, :2] - log.position[0, :2]).T).max() < reach


def test_the_previous_valid_plan_is_kept_through_an_invalid_answer():
    # Every other answer is the straight line through the buildings; the plan flown holds meanwhile.
    result, log = _fly("StraightEveryOther", max_time=60.0)
    assert result.outcome == "arrived" and result.min_clearance > 0.0
    invalid = [r for r in log.replans if r.decision == Decision.INVALID]
    assert result.invalid == len(invalid) >= 10
    assert sum(r.reason == Reason.PERIOD for r in invalid) >= 10  # kept: the period's reason, no new command
    assert all(r.why for r in invalid) and not any(r.why for r in log.replans if r.decision != Decision.INVALID)


def test_an_invalid_decision_and_its_why_are_in_the_json_log():
    result, log = _fly("GoalOnly", max_time=1.0)
    data = log.to_json(result)
    assert data["replans"][0]["decision"] == "invalid"
    assert data["replans"][0]["why"].startswith("it starts at (19, 19), not at the vehicle's cell")
    assert data["result"]["invalid"] == len(data["replans"])
