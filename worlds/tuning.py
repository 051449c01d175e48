"""The flight's tuning: every threshold of the plan policy, the safety layer, the tracker,
the crossing map, the motion prediction and the control, with its unit, default, range
and the physical argument for the default.

Each class is one optional table of a world file (``[policy]``, ``[safety]``,
``[tracker]``, ``[tracks]``, ``[crossing]``, ``[prediction]``, ``[control]``), read by the
same reader as the rest of the schema, so ``python -m worlds.schema_doc``
lists every key with its reason in docs/worlds.md. The flight reads its
numbers only from here (sim/decide/policy.py, sim/decide/safety.py,
sim/sensing/tracker.py, sim/sensing/crossing.py, sim/sensing/prediction.py,
sim/flight/builder.py); the defaults are the values the shipped flights fly
(flight version 2). The seeds that showed why a number matters are named in
the regression tests (tests/test_regressions.py), not here.

The arguments below quote the shipped battlefield's vehicle (cruise 5 m/s,
top speed 8 m/s, acceleration 4 m/s^2, the follower braking at 2.5 m/s^2,
1 m cells, a scan every 0.5 s). This module imports nothing of the project
but :mod:`worlds.keys`.
"""

from __future__ import annotations

from dataclasses import dataclass

from worlds.keys import key, keys_of


class Checked:
    """Checks, when built, every field given a value other than its default against its key.

    A world file's reader checks the same keys with the file's name; this catches what a
    program passes (``TrackerTuning(memory=-1.0)`` raises a ValueError naming the key).
    The defaults are checked once, by the tests.
    """

    def __post_init__(self) -> None:
        given = {name: getattr(self, name) for name, k in keys_of(type(self)) if getattr(self, name) != k.default}
        if given:
            from worlds.reader import Reader  # here: the reader imports the schema, which imports this module

            Reader(type(self).__name__).read(type(self), "arguments", {**given}, {
                name: k.default for name, k in keys_of(type(self)) if name not in given})


@dataclass(frozen=True)
class PolicyTuning(Checked):
    """The plan decisions: when a plan is kept, waited on, braked for or left (sim/decide/policy.py)."""

    yield_ratio: float = key(
        "number", "a plan blocked only by a predicted crossing is waited on rather than left for a way "
                  "round more than this many times as long", 1.2, minimum=1.0, maximum=10.0,
        reason="a front clears a crossing in 1-3 s (its length and two clearances at its speed); a way "
               "20 % longer than 50 m of plan costs 2 s at cruise, as much as the wait")
    yield_stay: float = key(
        "number", "once waiting for a crossing, the vehicle leaves only for a way round under this many "
                  "times as long", 1.05, minimum=1.0, maximum=10.0,
        reason="hysteresis: the way round's estimate moves by a few percent between scans as the "
               "vehicle drifts a cell, so one threshold alone flickers")
    yield_time: float = key(
        "number", "longest wait for a predicted crossing (and for a brake hold)", 5.0, unit="s",
        positive=True, maximum=60.0,
        reason="a front passes in a few seconds; a crossing still predicted after 5 s is a standing "
               "block, and the plan must go round it")
    yield_keep: float = key(
        "number", "where the vehicle waits must be this far from every front, now or passing",
        4.0, unit="m", nonneg=True, maximum=50.0,
        reason="the safety layer's clearance (about 1.3 m) and buffer (0.5 m) plus what a 4 m/s "
               "front covers in the half second before the next scan")
    brake_turn: float = key(
        "number", "a blocked plan's replacement turning more than this from the heading of a fast "
                  "vehicle is taken only once it has braked", 60.0, unit="deg", minimum=0.0, maximum=180.0,
        reason="at 5 m/s and 2.5 m/s^2 a turn of more than 60 degrees overshoots the corner by more "
               "than a cell (the follower cannot turn tighter than v^2 / a = 10 m)")
    brake_speed: float = key(
        "number", "below this speed a sharp replacement is flown where the vehicle is", 2.5, unit="m/s",
        nonneg=True, maximum=50.0,
        reason="braking from 2.5 m/s at 2.5 m/s^2 takes 1.25 m, about a cell: slower turns stay "
               "within the cell they start in")
    turn_back: float = key(
        "number", "a way round sets off back when its first leg is more than this from the plan's; "
                  "it is then taken only when shorter by the switch margin", 90.0, unit="deg",
        minimum=0.0, maximum=180.0,
        reason="past 90 degrees the vehicle must first cancel its speed along the plan, and the "
               "threat that closed the plan may close the way round next")
    first_leg: float = key(
        "number", "the first waypoint at least this far from the vehicle sets a path's direction",
        1.5, unit="cells", positive=True, maximum=10.0,
        reason="waypoints nearer than a cell and a half are the vehicle's own or a neighbouring cell's "
               "centre, whose bearing is rasterisation, not a direction")
    watch_period: float = key(
        "number", "between full scans the sensor takes a short look this often", 0.125, unit="s",
        minimum=0.01, maximum=10.0,
        reason="at cruise (5 m/s) the vehicle moves 0.6 m between looks, about half a cell")
    watch_range: float = key(
        "number", "how far the short look between scans reaches", 12.0, unit="m", positive=True,
        maximum=500.0,
        reason="the stopping distance from top speed (8^2 / (2 x 4) = 8 m) plus what top speed "
               "covers in a sensing period (4 m)")
    evade_patience: float = key(
        "number", "an evasion this long makes the planner replan during it", 0.75, unit="s",
        nonneg=True, maximum=60.0,
        reason="a dodge shorter than a scan and a half hands back a plan that still holds; a longer "
               "one means the threat moved the way, which only a replan learns")
    refuge_radius: float = key(
        "number", "with no path to the goal, the vehicle looks this far for a safer place to wait",
        10.0, unit="m", positive=True, maximum=500.0,
        reason="two seconds of cruise flight: farther refuges take longer to reach than a threat "
               "takes to arrive")
    fault_periods: int = key(
        "integer", "after a planner's fault, control periods of the hover command at least before the "
                   "flight ends (sim/flight/loop.py)", 3, minimum=1, maximum=1000,
        reason="the hover command must reach the controller and show in the log before the flight "
               "ends: three periods (0.0625 s at 48 Hz) cover the controller's one-period lag")
    fault_hover_speed: float = key(
        "number", "after a planner's fault, the flight ends once the vehicle is slower than this",
        0.2, unit="m/s", positive=True, maximum=50.0,
        reason="at 0.2 m/s the vehicle drifts less than a tenth of a cell (0.5 m) in the 0.25 s a "
               "hover's last correction takes: it has stopped where it braked")
    fault_brake_time: float = key(
        "number", "after a planner's fault, the flight ends at the latest this long after it",
        5.0, unit="s", positive=True, maximum=60.0,
        reason="braking from the top speed of 8 m/s at 2.5 m/s^2 takes 3.2 s; 5 s leaves the "
               "controller's settling beside it")


@dataclass(frozen=True)
class SafetyTuning(Checked):
    """The reactive layer under the planner (sim/decide/safety.py)."""

    horizon: float = key(
        "number", "how far ahead the commanded motion is predicted", 1.5, unit="s", positive=True,
        maximum=10.0,
        reason="braking from cruise at the acceleration limit takes 5 / 4 = 1.25 s, plus the "
               "velocity hold's lag (0.25 s)")
    margin: float = key(
        "number", "kept from a front beyond the vehicle radius and half a cell's diagonal", 0.3,
        unit="m", nonneg=True, maximum=10.0,
        reason="a front's position is known to about a third of a cell (the sensor's sample pitch)")
    samples: int = key(
        "integer", "time samples of a predicted move over the horizon", 12, minimum=2, maximum=200,
        reason="one sample per 0.125 s over 1.5 s: at top speed 1 m apart, a cell")
    spread: float = key(
        "number", "how fast a predicted front's uncertainty grows with the time it is extrapolated",
        0.25, unit="m/s", nonneg=True, maximum=50.0,
        reason="a patrol turning or speeding up departs from a straight line by about a quarter "
               "metre per second of extrapolation")
    commit: float = key(
        "number", "a move is flown this long before the vehicle can brake", 0.25, unit="s",
        positive=True, maximum=5.0,
        reason="the velocity hold's lag: its gain of 4 / s reaches the commanded velocity in about "
               "1 / 4 s")
    brake_span: float = key(
        "number", "the braked tail of a move is sampled over this many times the stopping time",
        1.2, minimum=1.0, maximum=10.0,
        reason="the stop comes at speed / accel; 20 % beyond it covers the hold's overshoot")
    buffer: float = key(
        "number", "an evasive move keeps this much beyond the clearance when it can", 0.5, unit="m",
        nonneg=True, maximum=10.0,
        reason="half a cell: a move that only grazes the clearance is lost to the next scan's "
               "rasterisation")
    handback: float = key(
        "number", "an evasion hands control back once the commanded motion keeps this share of the "
                  "buffer", 0.5, nonneg=True, maximum=1.0,
        reason="hysteresis: handing back at the evasion's own threshold makes it chatter between "
               "the command and the evasion at 48 Hz")
    stop_slack: float = key(
        "number", "a braked stop this far into the squares of the shield's static map is no contact",
        0.0, unit="samples", nonneg=True, maximum=2.0,
        reason="none: the shield's static map is the sensor's samples (a third of a cell a side), "
               "and the clearance already leaves the blind band of half a sample; a stop inside a "
               "hit sample's square is a contact the sensor cannot rule out (with whole cells and half "
               "a cell of slack an agent steering at a building touched it)")
    rest: float = key(
        "number", "where a move ends is checked this long past the horizon for a fast front coming "
                  "there", 2.5, unit="s", nonneg=True, maximum=30.0,
        reason="from rest the vehicle needs v / a = 2 s to reach top speed again; a front arriving "
               "in that time traps it")
    rest_samples: int = key(
        "integer", "time samples of the rest check", 5, minimum=1, maximum=100,
        reason="one per half second over 2.5 s, the sensing period")
    directions: int = key(
        "integer", "directions of the candidate evasive moves (each at full and half speed)", 16,
        minimum=4, maximum=360,
        reason="22.5 degrees apart: within a cell of any heading over the horizon's 2-3 m of travel")
    slow_share: float = key(
        "number", "the second ring of moves flies at this share of top speed", 0.5, positive=True,
        maximum=1.0,
        reason="a slower side-step keeps the vehicle's options when a fast one runs into a wall")
    gain: float = key(
        "number", "gain of the evasive velocity hold", 4.0, unit="1/s", positive=True, maximum=100.0,
        reason="a quarter-second time constant, the commit the layer's predictions assume, twelve "
               "control periods long")


@dataclass(frozen=True)
class TrackerTuning(Checked):
    """The fronts of moving threats from consecutive scans (sim/sensing/tracker.py)."""

    baseline: float = key(
        "number", "seconds between the scans compared", 0.9, unit="s", positive=True, maximum=10.0,
        reason="about two scans: a one-cell advance over one 0.5 s scan reads as 2 m/s however "
               "fast the threat moves; over 0.9 s the estimate's error halves")
    memory: float = key(
        "number", "a front is remembered this long after it was seen", 2.0, unit="s", nonneg=True,
        maximum=60.0,
        reason="a 1 m/s truck crosses a cell boundary only every second; four scans bridge the "
               "scans in which it appears not to move")
    hidden_memory: float = key(
        "number", "a front predicted inside a volume that is not moving is remembered this long",
        4.0, unit="s", nonneg=True, maximum=60.0,
        reason="a 3.5 m/s missile crossing a 14 m wide radar cylinder (radius 7 m) is hidden for 4 s")
    extent: float = key(
        "number", "the cells of a moving body within this distance of one of its fronts move with it",
        5.0, unit="m", positive=True, maximum=100.0,
        reason="the size of the largest threats (the convoy's 4 x 5 m trucks, 5 m wide missiles)")
    slow_speed: float = key(
        "number", "a group growing no faster than this counts as moving even when it vacated "
                  "nothing nearby", 4.0, unit="m/s", nonneg=True, maximum=50.0,
        reason="a threat leaving a volume that stays occupied vacates nothing; a radar popping up "
               "grows by its radius (6 m and more) at once, faster than any patrol")
    agree: float = key(
        "number", "the largest angle between a front's two motion estimates for the nearest-cell "
                  "one to be kept", 60.0, unit="deg", minimum=0.0, maximum=180.0,
        reason="a missile leaving a volume reads as growing sideways along its edge (90 degrees off); "
               "two estimates of one straight motion agree within 60 degrees")
    slack: float = key(
        "number", "cells of rasterisation slack on how far a threat moves between the scans", 1.5,
        unit="cells", nonneg=True, maximum=10.0,
        reason="a body's edge may fall in the next cell on either scan: one cell, and half a cell "
               "for the sensor's samples")
    history: int = key(
        "integer", "scans kept for the comparison", 8, minimum=2, maximum=1000,
        reason="4 s of scans: the baseline needs two, and a scan lost to a short look must not "
               "leave none old enough")


@dataclass(frozen=True)
class TrackTuning(Checked):
    """Moving bodies tracked with a constant-velocity Kalman filter (sim/sensing/tracks.py), and the
    threat speed bound the shield (sim/decide/safety.py) assumes."""

    speed_bound: float = key(
        "number", "the threat speed the shield assumes no threat exceeds", 5.0, unit="m/s",
        positive=True, maximum=340.0,
        reason="the fastest shipped threat is a 2.5 m/s missile drawn at up to 1.25 times its speed "
               "(3.1 m/s), a convoy truck at twice its speed 3.6 m/s; 5 m/s is cruise speed, which a "
               "vehicle at top speed (8 m/s) still outruns")
    measurement: float = key(
        "number", "standard deviation of a body's measured centre", 1.0, unit="m", positive=True,
        maximum=50.0,
        reason="a body's cells are 1 m squares whose edges fall in the next cell on either scan; a "
               "centroid of 10-20 cells moves by about half a cell when its rim does")
    accel_noise: float = key(
        "number", "spectral density of the white-noise acceleration of the constant-velocity model",
        1.0, unit="m^2/s^3", positive=True, maximum=1000.0,
        reason="a patrol turning a corner at 2.5 m/s changes its velocity by 2.5 m/s in about 2.5 s: "
               "an acceleration of about 1 m/s^2")
    gate: float = key(
        "number", "a body is associated with a track when its centre is within the track's reach "
                  "(speed bound times the time since) plus this", 3.0, unit="m", positive=True,
        maximum=100.0,
        reason="half the longest threat (a 5 m truck, a 5 m missile): a body half out of sight, or "
               "two bodies merging, moves its centre by that much at once")
    gate_factor: float = key(
        "number", "the reach of the gate is this many times the speed bound", 2.0, minimum=1.0,
        maximum=10.0,
        reason="a threat faster than the bound must still be tracked, so that the log can say the "
               "shield's assumption was broken; twice the bound keeps merged bodies apart at the "
               "shipped speeds")
    reshaped: float = key(
        "number", "a body whose cell count changed by more than this factor since its track last saw it "
                  "is measured with the gate as its noise", 1.5, minimum=1.0, maximum=100.0,
        reason="two trucks merging into one body, or a body half out of sight, move its centre by up "
               "to half a body without any motion; a body seen whole changes its count by a rim of "
               "cells, well under half")
    confirm: int = key(
        "integer", "scans a track must be seen in before it counts as a mover", 3, minimum=1,
        maximum=100,
        reason="two scans give a velocity; a third, inside the gate, rules out two unrelated blobs "
               "(a body in and out of the sensor's range)")
    lost: float = key(
        "number", "a track unseen this long is dropped", 1.0, unit="s", positive=True, maximum=60.0,
        reason="two scan periods: a body in view is seen every scan unless rays drop out; one hidden "
               "longer is born again when it shows (a gate grown over a longer gap took another "
               "body 20 m off, and read its jump as a speed over the bound)")
    moved: float = key(
        "number", "a confirmed track whose filtered position has moved this far from where it was "
                  "born is a mover: its cells leave the shield's static map", 1.5, unit="m",
        positive=True, maximum=100.0,
        reason="one and a half cells: more than the centroid's rasterisation jitter (half a cell "
               "each side), so a building's rim seen free at one angle stays static")


@dataclass(frozen=True)
class CrossingTuning(Checked):
    """The cells a tracked front passes while the vehicle would be there (sim/sensing/crossing.py)."""

    window: float = key(
        "number", "seconds either side of the vehicle's arrival at a cell that count", 1.0, unit="s",
        nonneg=True, maximum=30.0,
        reason="the arrival time is path length over cruise speed; the follower's corners and the "
               "front's speed estimate make it good to about a second")
    lookahead: float = key(
        "number", "how far ahead a front is extrapolated", 4.0, unit="s", nonneg=True, maximum=60.0,
        reason="a straight line holds for about one leg of a patrol; beyond 4 s it turns")
    min_speed: float = key(
        "number", "fronts slower than this are left to the motion inflation", 0.3, unit="m/s",
        nonneg=True, maximum=50.0,
        reason="a front slower than 0.3 m/s moves less than a cell in the lookahead: the inflation "
               "covers it")


@dataclass(frozen=True)
class PredictionTuning(Checked):
    """The growth of cells that moved in since the last scan (sim/sensing/prediction.py)."""

    horizon_periods: float = key(
        "number", "cells are grown by what their threat covers in this many sensing periods", 2.0,
        minimum=1.0, maximum=20.0,
        reason="until the scan after next: a threat first seen at one scan is only tracked at the "
               "next, and the plan flown meanwhile must keep clear of it")
    slack: float = key(
        "number", "cells of rasterisation slack on a threat's advance between two scans", 1.0,
        unit="cells", nonneg=True, maximum=10.0,
        reason="a body's edge may fall in the next cell on either scan")


@dataclass(frozen=True)
class ControlTuning(Checked):
    """The autopilot: PID gains by design, the follower's braking, their acceleration limits."""

    bandwidth: float = key(
        "number", "closed-loop bandwidth of the position PID (controllers/gains.py)", 2.0, unit="rad/s",
        positive=True, maximum=20.0,
        reason="a response time of about 0.5 s, the scan period, far below the 48 Hz loop's Nyquist "
               "rate (151 rad/s; controllers/gains.py refuses a fifth of it); benchmarks/vehicle.py "
               "shows the step responses")
    damping: float = key(
        "number", "damping ratio of the position loop", 0.8, positive=True, maximum=5.0,
        reason="exp(-pi 0.8 / 0.6) = 1.5 % overshoot: under a tenth of a metre at a 5 m waypoint "
               "step, inside the 0.25 m sensor margin")
    accel_cap: float = key(
        "number", "the PID's acceleration command never exceeds this", 6.0, unit="m/s^2",
        positive=True, maximum=100.0,
        reason="headroom over the 4 m/s^2 of the path for wind and drag, below the 0.6 g a small "
               "quadrotor can tilt to")
    accel_headroom: float = key(
        "number", "and never exceeds this many times the vehicle's acceleration limit", 1.5,
        minimum=1.0, maximum=10.0,
        reason="the PID corrects errors on top of the follower's path acceleration")
    follow_accel: float = key(
        "number", "the follower plans its speed changes with at most this acceleration", 2.5,
        unit="m/s^2", positive=True, maximum=50.0,
        reason="below the 4 m/s^2 limit, so the PID keeps room to correct and the safety layer's "
               "moves (at the full limit) are faster than the plan's")
