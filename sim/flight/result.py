"""What a flight returns: its :class:`MissionResult` and the :class:`Replan` records of its log."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class Replan:
    """One replan: when (s), why, iterations run, wall seconds, the planner's
    path length (cells, inf if none), waypoints flown, what was decided and,
    for a path not flown (decision "invalid"), what is wrong with it."""

    t: float
    reason: str
    iterations: int
    seconds: float
    length: float
    waypoints: int
    #: "kept" (the current plan stays; with reason "yield", the vehicle waits
    #: for a predicted crossing of it), "switched" (a shorter one replaced it),
    #: "blocked" (the current plan was blocked; with reason "brake", the
    #: vehicle brakes before it takes the replacement), "new" (no plan before), "none",
    #: "invalid" (the planner's path is no way to fly and was not flown: sim/decide/plan_check.py;
    #: the reason says what was flown instead: the plan kept, or "no path"'s refuge or hold)
    decision: str = "new"
    #: Whether the replan budget stopped the period's iterations early.
    cut: bool = False
    #: What is wrong with the planner's path when the decision is "invalid" ("" otherwise; a log
    #: written before this field reads as "").
    why: str = ""
    #: Simulated seconds from the scan to when the result was flown ([mission] latency; 0 with none).
    delay: float = 0.0
    # Reasons of a replan the planner gave no answer to: "abandoned" (past the replan
    # limit), "busy" (still running an abandoned one); "error": the planner failed.


@dataclass
class MissionResult:
    """The outcome and summary of one flight.

    Attributes
    ----------
    arrived : bool
    reason : str
        Why the mission ended, in words.
    flight_time : float
        Simulated seconds flown.
    distance : float
        Metres flown.
    replans : int
    min_clearance : float
        Least signed distance (m) from the vehicle to any box or active
        threat volume over the whole flight, from PyBullet.
    min_clearance_to : str
        The obstacle it was measured to.
    planning_seconds : float
        Wall seconds spent planning.
    wall_seconds : float
        Wall seconds of the whole flight.
    max_period_planning : float
        The longest single replan, wall seconds.
    ambushes : int
        Radars that switched on around the vehicle (see sim/flight/monitor.py);
        ``min_clearance`` leaves them out until the vehicle is clear.
    outcome : {"arrived", "collision", "timeout", "error", "interrupted"}
        "error": the planner failed (``reason`` names it and what it raised, in one
        line; the vehicle braked to a hover first), or the flight passed its wall limit;
        "interrupted": stopped from outside (Ctrl-C) before its end.
    reversals : int
        Times the flown route turned back on itself (sim/flight/metrics.py).
    plan_reversals : int
        Those of them flown on the plan, outside every evasion (sim/flight/metrics.py).
    evades : int
        Times the safety layer overrode the follower.
    over_bound : int
        Tracked threats that moved faster than the shield's speed bound (``[tracks]
        speed_bound``): the shield's assumption was broken, and a contact is then possible.
    intervention_share : float
        The share of the flight's control periods in which the safety layer overrode the
        follower's command (0 with no safety layer); times the flight time, the evasions' time.
    kept, switched, blocked : int
        Replan decisions (see :class:`Replan`).
    cut : int
        Replans whose iterations the replan budget stopped early.
    abandoned : int
        Replans the planner gave no answer to: abandoned at the replan limit, or
        with the planner still busy with an abandoned one (the plan flown, or a hover, held).
    invalid : int
        Replans whose path was no way to fly (decision "invalid"): not flown.
    nominal : bool
        True when the world's nominal values were flown (no scenario draw).
    """

    world: str
    planner: str
    seed: int
    arrived: bool
    reason: str
    flight_time: float
    distance: float
    replans: int
    min_clearance: float
    min_clearance_to: str
    planning_seconds: float
    wall_seconds: float
    max_period_planning: float
    frames: int = 0
    ambushes: int = 0
    outcome: str = "timeout"
    reversals: int = 0
    plan_reversals: int = 0
    evades: int = 0
    kept: int = 0
    switched: int = 0
    blocked: int = 0
    nominal: bool = False
    cut: int = 0
    abandoned: int = 0
    intervention_share: float = 0.0
    invalid: int = 0
    over_bound: int = 0

    @property
    def planning_share(self) -> float:
        return self.planning_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    def summary(self) -> str:
        """A few lines for people."""
        head = "ARRIVED" if self.arrived else "ERROR" if self.outcome == "error" else "FAILED"
        scenario = "nominal scenario" if self.nominal else "scenario drawn"
        return "\n".join(
            [
                f"{head} ({self.world}, {self.planner}, seed {self.seed}, {scenario}): {self.reason}",
                f"  flight time {self.flight_time:.1f} s, distance {self.distance:.1f} m, {self.replans} replans "
                f"(plan kept {self.kept}, switched {self.switched}, blocked {self.blocked}); "
                f"{self.evades} evasion(s) ({100 * self.intervention_share:.1f} % of the flight overridden), "
                f"{self.reversals} route reversal(s) ({self.plan_reversals} on the plan)"
                + (f"; {self.invalid} invalid path(s) not flown" if self.invalid else "")
                + (f"; {self.over_bound} threat(s) faster than the shield's speed bound" if self.over_bound else ""),
                f"  least clearance {self.min_clearance:.2f} m (to {self.min_clearance_to or '-'})"
                + (f"; ambushed by {self.ambushes} radar(s) switching on around it" if self.ambushes else ""),
                f"  wall {self.wall_seconds:.1f} s ({self.flight_time / max(self.wall_seconds, 1e-9):.1f}x real time), "
                f"planning {100 * self.planning_share:.0f} % of it, longest replan {1e3 * self.max_period_planning:.0f} ms"
                + (f"; {self.cut} replan(s) cut short by the budget" if self.cut else "")
                + (f"; {self.abandoned} replan(s) abandoned at the replan limit" if self.abandoned else ""),
            ]
        )
