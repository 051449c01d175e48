"""A flight that fails well (issue 28): a planner's fault ends the flight as outcome "error" after a brake
to a hover, with the log written and exit status 3; a replan past the replan limit is abandoned; the arena
and the sweep record a failing planner's rows as errors and go on. The planners are
benchmarks/faulty_planners.py's, each misbehaving one way."""

from __future__ import annotations

import csv
import json
import math
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from benchmarks import arena, faulty_planners, sweep
from benchmarks.runner.flight_task import FlightRun, fly, planner_raised
from planning.api import make_planner
from planning.grid import Grid, check_path
from sim.decide.planner_guard import PlannerFault, PlannerWorker, check_limit
from sim.flight import Flight, Mission
from worlds.tuning import PolicyTuning
from sim.run import main
from worlds import load

ROOT = Path(__file__).resolve().parents[1]
FAULTY = "benchmarks.faulty_planners:"


def _fly(cls: str, max_time: float = 4.0, limit: float | None = None, seed: int = 1, **kw):
    with Mission(load("static"), planner=FAULTY + cls, seed=seed, replan_limit=limit) as m:
        return m.run(max_time=max_time, **kw)


# -- the planner's faults ------------------------------------------------------------------
FAULTS = [
    ("RaiseInIterate", "iterate", "ValueError: boom in iterate"),
    ("RaiseInReset", "reset", "KeyError: 'pheromone'"),
    ("ExitInIterate", "iterate", "SystemExit: 0"),
    ("InterruptInIterate", "iterate", "KeyboardInterrupt"),
    ("GeneratorExitInIterate", "iterate", "GeneratorExit"),
    ("NanPath", "iterate", "integer array of cells, got dtype float64"),
    ("NegativeCells", "iterate", "leaves the 20 x 20 grid"),
    ("ThreeColumns", "iterate", "got shape ("),
    ("FloatPath", "iterate", "got dtype float64"),
    ("EmptyPath", "iterate", "got 0; no path is None"),
    ("BoolPath", "iterate", "got dtype bool"),
    ("HugePath", "iterate", "must hold 1 to 400 cells"),
    ("BadLength", "best_length", "got nan"),
    ("BestIsText", "best", "got dtype <U10"),
    ("MutatesGrid", "iterate", "read-only"),
    ("RaiseInWarmUp", "warm-up", "RuntimeError: kernels failed to compile"),
    ("ExitOneInWarmUp", "warm-up", "SystemExit: 1"),
]


@pytest.mark.parametrize("cls, where, what", FAULTS)
def test_a_planners_fault_ends_the_flight_as_an_error_naming_it_in_one_line(cls, where, what):
    result, log = _fly(cls)
    assert result.outcome == "error" and not result.arrived
    assert result.reason.startswith(f"planner {cls.lower()} failed in {where}: ")
    assert what in result.reason and "\n" not in result.reason
    assert log.replans[-1].reason == "error" and log.replans[-1].decision == "none"
    assert result.summary().startswith(f"ERROR (static, {FAULTY}{cls}")
    # Planning stopped at once (t = 0): a few control periods of hovering where it stood.
    assert 3 <= len(log.t) < 48 and np.ptp(log.setpoint, axis=0).max() < 1e-9


def test_a_fault_in_flight_brakes_the_vehicle_to_a_hover_before_the_flight_ends():
    result, log = _fly("RaiseOnThirdReplan", max_time=20.0)
    assert result.outcome == "error" and "RuntimeError: third replan" in result.reason
    t_fault = log.replans[-1].t
    assert [r.reason for r in log.replans].count("error") == 1 and t_fault > 0.0
    after = log.t > t_fault + 1e-9
    assert np.linalg.norm(log.velocity[~after][-1, :2]) > 0.5  # it was flying
    assert np.ptp(log.setpoint[after], axis=0).max() < 1e-9  # one hover point from the fault on
    assert np.linalg.norm(log.velocity[-1, :2]) < PolicyTuning().fault_hover_speed
    assert log.t[-1] - t_fault <= PolicyTuning().fault_brake_time


def test_a_planner_that_answers_well_flies_on():
    for cls in ("ListPath", "Uint8Path"):
        result, log = _fly(cls, max_time=40.0)
        assert result.outcome == "arrived", result.reason


def test_a_planner_with_no_path_is_no_fault():
    result, log = _fly("NeverFinds", max_time=2.0)
    assert result.outcome == "timeout" and {r.reason for r in log.replans} == {"no path"}


# -- sim.run -------------------------------------------------------------------------------
def _run(tmp_path: Path, cls: str, *extra: str) -> tuple[int, dict]:
    log = tmp_path / "l.json"
    code = main(["--world", "static", "--planner", FAULTY + cls, "--no-video", "--quiet", "--max-time", "5",
                 "--log", str(log), *extra])
    return code, json.loads(log.read_text())


@pytest.mark.parametrize("cls", ["RaiseInIterate", "RaiseInReset", "ExitInIterate", "InterruptInIterate",
                                 "NanPath", "EmptyPath", "RaiseInWarmUp"])
def test_sim_run_exits_3_on_a_planners_fault_and_writes_the_log(cls, tmp_path, capsys):
    code, log = _run(tmp_path, cls)
    out = capsys.readouterr().out.splitlines()
    assert code == 3
    assert log["result"]["outcome"] == "error" and log["replans"][-1]["reason"] == "error"
    assert out[0].startswith("ERROR (") and f"planner {cls.lower()} failed in" in out[0]
    assert log["result"]["reason"] in out[0]


def test_sim_run_keeps_0_1_and_2(tmp_path, capsys):
    assert _run(tmp_path, "NeverFinds")[0] == 1
    assert main(["--world", "static", "--no-video", "--log", str(tmp_path / "x.json"), "--replan-limit", "0"]) == 2
    assert "--replan-limit" in capsys.readouterr().err
    assert main(["--world", "static", "--planner", FAULTY + "Steady", "--no-video", "--quiet",
                 "--log", str(tmp_path / "y.json")]) == 0


@pytest.mark.timeout(180)
def test_system_exit_0_from_the_planner_is_exit_status_3_of_the_process(tmp_path):
    log = tmp_path / "l.json"
    done = subprocess.run([sys.executable, "-m", "sim.run", "--world", "static", "--planner",
                           FAULTY + "ExitInIterate", "--no-video", "--quiet", "--log", str(log)],
                          cwd=ROOT, capture_output=True, text=True, timeout=150)
    assert done.returncode == 3, done.stderr
    assert "planner exitiniterate failed in iterate: SystemExit: 0" in done.stdout
    assert json.loads(log.read_text())["result"]["outcome"] == "error"


@pytest.mark.timeout(180)
def test_a_real_ctrl_c_still_interrupts_a_flight_waiting_for_its_planner(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "sim.run", "--world", "static", "--planner", FAULTY + "Hangs",
                             "--replan-limit", "600", "--no-video", "--log", str(tmp_path / "l.json")],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "preparing" in proc.stderr.readline() + proc.stderr.readline()
        time.sleep(3.0)  # past the set-up: waiting on the planner's first replan, which never returns
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    # The stop request is not held up by the planner: the replan under way is abandoned.
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1].startswith("interrupted (SIGINT) at t = ") and "Traceback" not in err
    assert "failed in" not in err
    assert json.loads((tmp_path / "l.partial.json").read_text())["result"]["outcome"] == "interrupted"


# -- the replan limit ----------------------------------------------------------------------
@pytest.mark.timeout(60)
@pytest.mark.parametrize("cls", ["SleepsInIterate", "SleepsInReset", "Hangs"])
def test_a_replan_past_the_limit_is_abandoned_and_the_flight_goes_on(cls):
    result, log = _fly(cls, max_time=3.0, limit=0.5)
    reasons = [r.reason for r in log.replans]
    assert result.outcome == "timeout" and "abandoned" in reasons and "busy" in reasons
    assert result.abandoned == reasons.count("abandoned") + reasons.count("busy") >= 2
    assert all(r.decision == "none" and r.iterations == 0 for r in log.replans)  # no plan: a hover
    assert np.linalg.norm(log.position[-1, :2] - log.position[0, :2]) < 0.5
    assert "abandoned at the replan limit" in result.summary()


@pytest.mark.timeout(60)
def test_a_planner_back_from_an_abandoned_call_is_called_again_and_flies():
    faulty_planners.GATE.clear()
    with Mission(load("static"), planner=FAULTY + "GatedWarmUp", seed=1, replan_limit=0.2) as m:
        flight = Flight(m, max_time=60.0)
        while [r.reason for r in flight.log.replans].count("busy") < 3:  # its warm-up holds it
            assert not flight.step()
        faulty_planners.GATE.set()
        while not flight.step():
            pass
        result, log = flight.result()
    decisions = [r.decision for r in log.replans]
    assert log.replans[0].reason == "busy" and "new" in decisions
    assert all(r.reason == "busy" for r in log.replans[: decisions.index("new")])
    assert result.outcome == "arrived", result.reason


@pytest.mark.timeout(60)
def test_a_late_exception_of_an_abandoned_replan_is_a_fault():
    with Mission(load("static"), planner=FAULTY + "SleepsThenRaises", seed=1, replan_limit=0.5) as m:
        flight = Flight(m, max_time=60.0)
        while [r.reason for r in flight.log.replans].count("busy") < 2:
            assert not flight.step()
        while m.cycle.replanner.worker.busy:  # its nap ends, and it raises
            time.sleep(0.05)
        while not flight.step():
            pass
        result, log = flight.result()
    assert result.outcome == "error" and "(a call abandoned at the limit)" in result.reason
    assert "RuntimeError: late failure" in result.reason and log.replans[-1].reason == "error"


@pytest.mark.timeout(30)
def test_the_worker_is_busy_until_an_abandoned_call_returns_and_drops_its_value():
    worker = PlannerWorker("p", 0.05)
    release = threading.Event()
    assert worker.call(lambda: release.wait(10) and "late") == (False, None)
    assert worker.busy
    with pytest.raises(RuntimeError, match="abandoned call"):
        worker.call(lambda: "again")
    release.set()
    while worker.busy:
        time.sleep(0.01)
    assert worker.call(lambda: "fresh") == (True, "fresh")
    with pytest.raises(PlannerFault, match=r"^planner p failed in x: SystemExit: 4$"):
        worker.call(sys.exit, 4, where="x")
    worker.close()


@pytest.mark.parametrize("bad", [0, -1.0, math.nan, math.inf, True, "1", 3601.0])
def test_a_bad_replan_limit_is_refused(bad):
    with pytest.raises(ValueError, match="replan_limit"):
        check_limit(bad)
    with pytest.raises(ValueError, match="replan_limit"):
        Mission(load("static"), replan_limit=bad)


def test_a_world_file_sets_the_replan_limit(tmp_path):
    text = (ROOT / "worlds" / "static.toml").read_text().replace("seed = 1\n", "seed = 1\nreplan_limit = 0.5\n")
    (tmp_path / "w.toml").write_text(text)
    spec = load(tmp_path / "w.toml")
    assert spec.mission.replan_limit == 0.5
    with Mission(spec, planner=FAULTY + "Steady") as m:
        assert m.replan_limit == 0.5 and m.meta["inputs"]["replan_limit"] == 0.5


def test_a_flight_past_its_wall_limit_is_an_error():
    result, _ = _fly("Steady", max_time=60.0, wall_limit=1e-6)
    assert result.outcome == "error" and "wall limit of 1e-06 s" in result.reason


# -- the planner protocol ------------------------------------------------------------------
@pytest.mark.parametrize("path, words", [
    (np.array([[0.0, 1.0]]), "dtype float64"), (np.array([[0, 0, 0]]), "shape (1, 3)"),
    (np.zeros(4, dtype=int), "shape (4,)"), (np.empty((0, 2), dtype=int), "got 0"),
    (np.array([[True, False]]), "dtype bool"), ([[0, 1], [2]], "got list"), (np.array([[5, 0]]), "cell 0 is (5, 0)"),
])
def test_check_path_refuses_what_it_would_have_to_change(path, words):
    with pytest.raises(ValueError, match="path") as err:
        check_path(path, (5, 5))
    assert words in str(err.value)


def test_check_path_keeps_an_integer_answer():
    p = np.array([[0, 0], [1, 1]])
    assert check_path(p, (2, 2)) is p and check_path([(0, 0), (1, 1)], (2, 2)).dtype == np.int64


def test_planner_iterate_no_longer_truncates_a_float_path():
    p = make_planner(FAULTY + "FloatPath")
    p.reset(Grid(np.zeros((5, 5), dtype=bool)), (0, 0), (4, 4))
    with pytest.raises(ValueError, match="float64"):
        p.iterate()


# -- the arena and the sweep ---------------------------------------------------------------
@pytest.mark.timeout(300)
def test_the_arena_records_a_failing_planner_as_error_rows_and_flies_the_others(tmp_path):
    out = tmp_path / "flights.csv"
    planners = ["astar", FAULTY + "Steady", FAULTY + "ExitInIterate", FAULTY + "InterruptInIterate"]
    assert arena.main(["--worlds", "static", "--planners", *planners, "--seeds", "3,4", "--max-time", "4",
                       "--executor", "inline", "--quiet", "--no-plot", "--out", str(out)]) == 0
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 8
    for r in rows:
        bad = "Exit" in r["planner"] or "Interrupt" in r["planner"]
        assert (r["outcome"] == "error") == bad and (r["error"] != "") == bad
    errors = {r["error"] for r in rows if r["error"]}
    assert errors == {"planner exitiniterate failed in iterate: SystemExit: 0",
                      "planner interruptiniterate failed in iterate: KeyboardInterrupt"}
    assert (tmp_path / "flights_summary.md").is_file()


def test_an_arena_flight_past_its_flight_limit_is_an_error_row():
    row = fly(FlightRun.make("static", FAULTY + "Steady", 3, 0.0, flight_limit=1e-6))
    assert row["outcome"] == "error" and "wall limit" in row["error"] and row["flight_time"] < 1.0
    assert FlightRun.make("static", "astar", 3, 0.0, flight_limit=5.0).run_id == \
        FlightRun.make("static", "astar", 3, 0.0).run_id  # a bound, not the flight's definition


def _constructor_run(cls: str) -> FlightRun:
    """An arena flight of ``cls``, whose constructor raises (so FlightRun.make cannot build its record)."""
    return FlightRun(**{**FlightRun.make("static", FAULTY + "Steady", 3, 0.0).__dict__, "planner": FAULTY + cls})


@pytest.mark.parametrize("cls, what", [("ExitsInConstructor", "SystemExit: 5"),
                                       ("InterruptsInConstructor", "KeyboardInterrupt")])
def test_what_a_constructor_raises_is_an_error_row_and_sim_run_exit_3(cls, what, tmp_path, capsys):
    row = fly(_constructor_run(cls))
    assert row["outcome"] == "error"
    assert row["error"] == f"PlannerFault: planner {FAULTY}{cls} failed in its construction: {what}"
    assert main(["--world", "static", "--planner", FAULTY + cls, "--no-video", "--log", str(tmp_path / "l.json")]) == 3
    assert capsys.readouterr().err.strip().splitlines()[-1] == f"error: {row['error'].split(': ', 1)[1]}"
    assert not (tmp_path / "l.json").exists()


def test_a_keyboard_interrupt_outside_the_guard_is_contained_only_where_it_cannot_be_a_ctrl_c():
    assert planner_raised(SystemExit(0)) and planner_raised(GeneratorExit())
    # The handler is set here, not assumed: a library loaded by an earlier test may have set its own.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert not planner_raised(KeyboardInterrupt())  # Python's own Ctrl-C handler: it may be the user's
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # as in a pool worker: no Ctrl-C reaches it
        assert planner_raised(KeyboardInterrupt())
    finally:
        signal.signal(signal.SIGINT, previous)


@pytest.mark.timeout(300)
def test_the_sweep_records_a_failing_planner_as_error_rows_and_goes_on(tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text('scenarios = ["grid:10x10:0.2", "dynamic:10x10:0.2:2", "world:static"]\nseeds = 1\niterations = 3\n'
                 f'[planners.steady]\nname = "{FAULTY}Steady"\n'
                 f'[planners.exits]\nname = "{FAULTY}ExitInIterate"\n'
                 f'[planners.interrupts]\nname = "{FAULTY}InterruptInIterate"\n')
    out = tmp_path / "r.csv"
    assert sweep.main(["--file", str(f), "--executor", "inline", "--out", str(out), "--quiet"]) == 0
    rows = {(r["scenario"], r["planner"]): r for r in csv.DictReader(out.open())}
    assert len(rows) == 9
    for (scenario, planner), r in rows.items():
        assert (r["error"] != "") == (planner != "steady"), (scenario, planner, r["error"])
    assert "SystemExit: 0" in rows[("grid:10x10:0.2", "exits")]["error"]
    assert "KeyboardInterrupt" in rows[("dynamic:10x10:0.2:2", "interrupts")]["error"]
    assert rows[("world:static", "exits")]["error"] == "planner exitiniterate failed in iterate: SystemExit: 0"
    assert rows[("world:static", "steady")]["success"] == "True"

